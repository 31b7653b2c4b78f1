// nrmc-launch COMPOSE.pbtxt [--inventory FILE] [--domain N] [--out DIR] [--bin-dir DIR]
//             [--cyclone-config FILE] [--timeout S] [--quiet] [--help]
// Runs a compose file's five-process graph locally or across hosts; see launcher.h.
#include <cstdio>
#include <string>
#include <vector>

#include "launcher/launcher.h"

int main(int argc, char** argv) {
  const auto options = nrmc::launcher::ParseLaunchArgs(std::vector<std::string>(argv + 1, argv + argc));
  if (!options.ok()) {
    std::fprintf(stderr, "nrmc-launch: %s\n%s", options.status().message().c_str(), nrmc::launcher::LaunchUsage());
    return 2;
  }
  if (options->help) {
    std::fputs(nrmc::launcher::LaunchUsage(), stdout);
    return 0;
  }
  return nrmc::launcher::RunLaunch(*options);
}
