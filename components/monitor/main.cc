// nrmc-monitor: the tool kept open beside a run (ps, topics, hz, echo,
// latency, watch); see docs/monitor.md. Exit codes: 0 done, 1 a DDS error or
// no data, 2 bad usage.
#include <cstdio>
#include <string>
#include <vector>

#include "monitor/args.h"
#include "monitor/commands.h"
#include "runtime/loop.h"

int main(int argc, char** argv) {
  nrmc::runtime::BlockShutdownSignals();  // before DDS starts its threads
  const std::vector<std::string> arguments(argv + 1, argv + argc);
  const nrmc::Result<nrmc::monitor::Args> args = nrmc::monitor::ParseArgs(arguments);
  if (!args.ok()) {
    std::fprintf(stderr, "nrmc-monitor: %s (see nrmc-monitor --help)\n", args.status().message().c_str());
    return 2;
  }
  return nrmc::monitor::RunCommand(*args);
}
