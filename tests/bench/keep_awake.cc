// nrmc-keep-awake: keeps CPUs from halting while it runs (runtime::KeepAwake:
// a SCHED_IDLE spinner per CPU), until SIGINT/SIGTERM or --seconds. For
// deploy/bench-realtime.sh: a variant whose nodes keep their CPUs awake
// measures its transport baselines (ddsperf, nrmc-bench-image-hop) the same way.
//   nrmc-keep-awake [--cpus LIST] [--seconds S]
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>
#include <chrono>

#include "runtime/scheduling.h"

namespace {
volatile std::sig_atomic_t stop = 0;
void OnSignal(int) { stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  std::vector<unsigned> cpus;
  double seconds = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--cpus" && i + 1 < argc) {
      if (auto s = nrmc::runtime::ParseCpuList(argv[++i], &cpus); !s.ok()) {
        std::fprintf(stderr, "nrmc-keep-awake: --cpus: %s\n", s.message().c_str());
        return 2;
      }
    } else if (a == "--seconds" && i + 1 < argc) {
      char* end = nullptr;
      seconds = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(seconds > 0)) {
        std::fprintf(stderr, "nrmc-keep-awake: --seconds %s: not a positive number\n", argv[i]);
        return 2;
      }
    } else {
      std::fprintf(stderr, "usage: nrmc-keep-awake [--cpus LIST] [--seconds S]\n");
      return 2;
    }
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  auto awake = nrmc::runtime::KeepAwake::Start(cpus);
  if (!awake.ok()) {
    std::fprintf(stderr, "nrmc-keep-awake: %s\n", awake.status().message().c_str());
    return 1;
  }
  std::fprintf(stderr, "nrmc-keep-awake: CPUs %s awake\n", nrmc::runtime::FormatCpuList((*awake)->cpus()).c_str());
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!stop && (seconds == 0 || std::chrono::steady_clock::now() < until))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return 0;
}
