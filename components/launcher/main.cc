// nrmc-launch COMPOSE.pbtxt [--inventory FILE] [--domain N] [--out DIR] [--bin-dir DIR]
//             [--cyclone-config FILE] [--timeout S] [--quiet] [--help]
// Runs a compose file's five-process graph locally or across hosts; see launcher.h.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "launcher/launcher.h"

int main(int argc, char** argv) {
  // Every component links OpenBLAS (the PCA) and loads OpenCV's LAPACK through it;
  // its pthread build starts a worker pool from a library constructor that
  // spins ~180 ms of CPU at start in each process: five processes on two cores
  // stalled a realtime graph's first frames (the tracker lost features). The
  // nrmc code runs BLAS single-threaded anyway (core/leading_svd.cc); children
  // inherit this (a value the user set is kept). docs/design.md, "PCA algorithm".
  setenv("OPENBLAS_NUM_THREADS", "1", 0);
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
