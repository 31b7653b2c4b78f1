// nrmc-monitor's command line: a subcommand, its arguments and options,
// each checked once here (range, known topic, option allowed for the
// subcommand) with an error that names the bad argument. Pure.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"

namespace nrmc::monitor {

enum class Command { kHelp, kPs, kTopics, kHz, kEcho, kLatency, kWatch };

struct Args {
  Command command = Command::kHelp;
  uint32_t domain = 0;
  std::string security_dir;                  // --security DIR: DDS Security as identity "monitor" (read-only)
  bool shared_memory = false;                // --shared-memory: read the image over iceoryx (runtime::UseSharedMemory)
  double wait_s = 2;                         // ps, topics: discovery time
  bool verbose = false;                      // topics
  std::vector<std::string> topics;           // hz, echo: one; latency: any (empty: the periodic ones)
  double window_s = 5;                       // hz: sliding window
  double duration_s = 0;                     // hz, echo, latency, watch; 0: until count / signal
  int64_t count = 0;                         // hz, echo; 0: no limit
  std::vector<std::string> deadline_topics;  // watch
};

// Parses the arguments after the program name. Errors (InvalidArgument)
// name the argument: unknown subcommand or option, an option the
// subcommand does not take, a value out of range, an unknown topic.
Result<Args> ParseArgs(const std::vector<std::string>& argv);

// The --help text.
std::string Usage();

}  // namespace nrmc::monitor
