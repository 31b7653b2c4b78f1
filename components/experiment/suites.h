// The paper's experiments and the ablations, as suites that run scenarios
// over many seeds and write CSV (one row per run), PNG plots and a markdown
// section with tables (the report).
//
// Suites: manifold (eigen-space curves and energies), prediction (error
// against horizon from the reference pose, the manifold and the Fourier-EKF
// baseline, per motion), robustness (camera-matrix and depth noise at a pose
// r' away from the reference, open- and closed-loop), throbbing (SNR sweep
// against the unpredictable-noise floor), cancellation (rho per control mode
// x motion), ablation (frame rates, loop delay with and without a covering
// horizon). Runs within a suite are spread over the machine's cores; each run
// is deterministic for its seed.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/status.h"

namespace nrmc {

struct SuiteOptions {
  std::string out_dir = "out/experiments";
  int seeds = 0;        // 0: the suite's default (20 robustness, 10 prediction and cancellation, 5 elsewhere)
  bool quick = false;   // the reduced sweep CI runs: few seeds, short runs, few levels
  int threads = 0;      // 0: hardware concurrency
};

struct SuiteResult {
  std::string name;
  std::string markdown;                  // the report section (tables, figure links)
  std::map<std::string, double> findings;  // named numbers the tests assert on
  std::vector<std::string> files;        // everything written (CSV, PNG)
};

const std::vector<std::string>& SuiteNames();

// Runs one suite, writing into options.out_dir (created if missing). Errors:
// unknown suite, the output cannot be written, a run that cannot start
// (individual runs that fail are counted in the tables, not fatal).
Result<SuiteResult> RunSuite(const std::string& name, const SuiteOptions& options);

}  // namespace nrmc
