#include "runtime/node_main.h"

#include "runtime/topic_table.h"

namespace nrmc::runtime {
namespace {

void PrintHelp(const NodeInfo& info) {
  std::printf("usage: nrmc-%s [--config FILE] [--domain N] [--shared-memory] [--cpus LIST] [--rt-priority N] [--keep-awake]\n"
              "       [--print-config] [--help]\n\n%s\n\n",
              info.name, info.summary);
  std::printf("  --config FILE   configuration, protobuf text format (message nrmc.config.%s,\n"
              "                  idl/config.proto); every field has a default\n"
              "  --domain N      DDS domain id, 0..%u (default 0)\n"
              "  --shared-memory the image over shared memory (iceoryx; needs a running iox-roudi,\n"
              "                  which nrmc-launch starts per host with shared_memory: true)\n"
              "  --cpus LIST     pin the process (and every thread it starts) to these CPUs, e.g. 1 or 0,2-3\n"
              "  --rt-priority N SCHED_FIFO priority 1..99 for the process and its threads (root or\n"
              "                  CAP_SYS_NICE; docs/design.md, \"Real-time scheduling\")\n"
              "  --keep-awake    a SCHED_IDLE thread spins on each of the process's CPUs while it runs, so\n"
              "                  an idle CPU never halts (a halted vCPU took 1-3 ms to wake here)\n"
              "  --print-config  print the effective configuration and exit\n\n",
              info.config_type, kMaxDomainId);
  std::printf("DDS: loopback only unless CYCLONEDDS_URI names another Cyclone configuration.\nPorts:\n");
  for (const PortDoc& p : info.ports) {
    const TopicInfo* t = FindTopic(p.topic);
    std::printf("  %-4s %-28s %-30s %s%s%s\n", p.direction, p.topic, t ? t->type_name() : "?",
                t ? DescribeTopicQos(*t).c_str() : "unknown topic", p.note.empty() ? "" : " ", p.note.c_str());
  }
  std::printf("Exit status: %d done (also after SIGINT/SIGTERM), %d failed (the cause is the last stderr line;\n"
              "the launcher does not restart it), %d bad flags or configuration.\n",
              kExitDone, kExitFailed, kExitUsage);
}

}  // namespace

int ParseNodeArgs(int argc, char** argv, const NodeInfo& info, NodeArgs* args, bool* print_config) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s: %s needs a value (see --help)\n", info.name, flag);
        return nullptr;
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      PrintHelp(info);
      return 0;
    } else if (a == "--config") {
      const char* v = value("--config");
      if (!v) return 2;
      args->config_path = v;
    } else if (a == "--domain") {
      const char* v = value("--domain");
      if (!v) return 2;
      char* end = nullptr;
      const long d = std::strtol(v, &end, 10);
      if (*v == '\0' || *end != '\0' || d < 0 || d > static_cast<long>(kMaxDomainId)) {
        std::fprintf(stderr, "%s: --domain %s: not an integer in [0, %u]\n", info.name, v, kMaxDomainId);
        return 2;
      }
      args->domain = static_cast<uint32_t>(d);
    } else if (a == "--shared-memory") {
      args->shared_memory = true;
    } else if (a == "--cpus") {
      const char* v = value("--cpus");
      if (!v) return 2;
      if (Status s = ParseCpuList(v, &args->scheduling.cpus); !s.ok()) {
        std::fprintf(stderr, "%s: --cpus: %s\n", info.name, s.message().c_str());
        return 2;
      }
    } else if (a == "--rt-priority") {
      const char* v = value("--rt-priority");
      if (!v) return 2;
      char* end = nullptr;
      const long p = std::strtol(v, &end, 10);
      if (*v == '\0' || *end != '\0' || p < 0 || p > 98) {
        std::fprintf(stderr, "%s: --rt-priority %s: not an integer in [0, 98] (0: the normal scheduler)\n", info.name, v);
        return 2;
      }
      args->scheduling.rt_priority = static_cast<int>(p);
    } else if (a == "--keep-awake") {
      args->scheduling.keep_awake = true;
    } else if (a == "--print-config") {
      *print_config = true;
    } else {
      std::fprintf(stderr, "%s: unknown argument '%s' (see --help)\n", info.name, a.c_str());
      return 2;
    }
  }
  return -1;
}

}  // namespace nrmc::runtime
