// The shared main() of the five processes: flags, configuration, signals,
// participant, then the node's Run. A process's main.cc is one call:
//
//   return nrmc::runtime::NodeMain<CameraSimConfig>(argc, argv, kInfo, Validate, Run);
//
// Flags: --config FILE (protobuf text; defaults when absent), --domain N,
// --shared-memory (the image over iceoryx; runtime/participant.h), --cpus LIST
// and --rt-priority N (runtime/scheduling.h), --print-config, --help (prints
// the ports and the exit codes). Exit codes
// (runtime/exit_codes.h): 0 done (also after SIGINT/SIGTERM), 1 the node
// failed (Run's error, printed last as "<name>: failed: <cause>"), 2 bad
// flags or configuration. 1 and 2 mean the run cannot work: the launcher
// does not restart them, whatever the restart policy (docs/design.md,
// "Failing fast"); a node whose run cannot go on returns its cause from Run.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <google/protobuf/text_format.h>

#include "config/config.h"
#include "core/status.h"
#include "runtime/exit_codes.h"
#include "runtime/loop.h"
#include "runtime/participant.h"
#include "runtime/qos.h"
#include "runtime/scheduling.h"

namespace nrmc::runtime {

// A port as --help shows it: the type and the QoS come from the topic table
// (runtime/topic_table.h), the note says when the node uses it.
struct PortDoc {
  const char* direction;  // "in" | "out"
  const char* topic;      // a runtime::topics name
  std::string note = {};  // e.g. "(predictive)"
};

struct NodeInfo {
  const char* name;
  const char* summary;
  const char* config_type;
  std::vector<PortDoc> ports;
};

struct NodeArgs {
  std::string config_path;
  uint32_t domain = 0;
  Scheduling scheduling;
  bool shared_memory = false;  // --shared-memory: runtime::UseSharedMemory
};

// Parses the flags; returns the exit code to use now (help, error) or -1 to go on.
int ParseNodeArgs(int argc, char** argv, const NodeInfo& info, NodeArgs* args, bool* print_config);

template <typename Config>
int NodeMain(int argc, char** argv, const NodeInfo& info,
             Status (*validate)(const Config&, const std::string& source),
             const std::function<Status(const Config&, const Participant&)>& run) {
  NodeArgs args;
  bool print_config = false;
  if (int code = ParseNodeArgs(argc, argv, info, &args, &print_config); code >= 0) return code;
  BlockShutdownSignals();
  Config config;
  const std::string source = args.config_path.empty() ? "<defaults>" : args.config_path;
  if (!args.config_path.empty()) {
    if (Status s = config::LoadTextConfig(args.config_path, &config); !s.ok()) {
      std::fprintf(stderr, "%s: %s\n", info.name, s.message().c_str());
      return kExitUsage;
    }
  }
  if (Status s = validate(config, source); !s.ok()) {
    std::fprintf(stderr, "%s: %s\n", info.name, s.message().c_str());
    return kExitUsage;
  }
  if (print_config) {
    std::string text;
    google::protobuf::TextFormat::PrintToString(config, &text);
    std::fputs(text.c_str(), stdout);
    return kExitDone;
  }
  // Before the participant: Cyclone's threads inherit the CPUs and the priority (the loop
  // thread drops one below them when its loop starts: runtime/scheduling.h).
  if (!args.scheduling.cpus.empty() || args.scheduling.rt_priority != 0) {
    if (Status s = ApplyScheduling(args.scheduling); !s.ok()) {
      std::fprintf(stderr, "%s: %s\n", info.name, s.message().c_str());
      return kExitUsage;
    }
    std::fprintf(stderr, "%s: scheduling: %s%s\n", info.name, DescribeScheduling().c_str(),
                 args.scheduling.rt_priority != 0
                     ? (" (the DDS threads; the loop at " + std::to_string(args.scheduling.rt_priority) + ")").c_str()
                     : "");
  }
  std::unique_ptr<KeepAwake> awake;  // for the whole run: the spinners stop when it ends
  if (args.scheduling.keep_awake) {
    auto k = KeepAwake::Start(args.scheduling.cpus);
    if (!k.ok()) {
      std::fprintf(stderr, "%s: %s\n", info.name, k.status().message().c_str());
      return kExitUsage;
    }
    awake = std::move(k).value();
    std::fprintf(stderr, "%s: keeping CPUs %s awake (a SCHED_IDLE spinner on each: docs/design.md, \"Real-time scheduling\")\n",
                 info.name, FormatCpuList(awake->cpus()).c_str());
  }
  if (args.shared_memory) UseSharedMemory();
  auto participant = Participant::Create(args.domain, info.name);
  if (!participant.ok()) {
    std::fprintf(stderr, "%s: %s\n", info.name, participant.status().message().c_str());
    return kExitFailed;
  }
  const Status s = run(config, *participant);
  if (!s.ok()) {
    std::fprintf(stderr, "%s: failed: %s\n", info.name, s.message().c_str());
    return kExitFailed;
  }
  return kExitDone;
}

}  // namespace nrmc::runtime
