// nrmc-replay: see replay.h.
#include <cstdio>
#include <string>
#include <vector>

#include "recorder/replay.h"

int main(int argc, char** argv) {
  const auto options = nrmc::recorder::ParseReplayArgs(std::vector<std::string>(argv + 1, argv + argc));
  if (!options.ok()) {
    std::fprintf(stderr, "nrmc-replay: %s\n%s", options.status().message().c_str(), nrmc::recorder::ReplayUsage());
    return 2;
  }
  if (options->help) {
    std::fputs(nrmc::recorder::ReplayUsage(), stdout);
    return 0;
  }
  return nrmc::recorder::RunReplay(*options);
}
