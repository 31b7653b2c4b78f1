// The textured suite of nrmc-experiment (docs/design.md, "Natural features";
// README, "Textured surface and natural features"): for each motion
// (oscillatory, throbbing at 10 dB, cardiac with two rhythms, nonrigid), rho,
// the one-frame prediction error and the tracked features' largest distance
// from their points' true projections on the textured surface with N = 20,
// 50, 100, 200 natural features (LK), against the same motion with blobs (4
// on compose/oscillatory.pbtxt's 0.2 m square; N on a 0.4 m square, which
// spreads them over the central half of the view as the natural features
// are, 23 px or more apart at N = 200). Quick: oscillatory and throbbing,
// N = 50 against 4 blobs, 6 s of cancelling.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "core/stages/run_config.h"
#include "core/status.h"
#include "experiment/suites.h"

namespace nrmc {

// The experiments' configuration of a run (suites.cc: their common conditions).
using TexturedBase = std::function<SimulationConfig(const std::string& motion, uint64_t seed)>;

// Runs the suite over `seeds` seeds on `threads` threads from `base`; appends its tables
// to result->markdown, its numbers to result->findings (rho_, prediction_px_,
// track_px_ (largest over seeds), lost_frames_ (sum) + motion + "_lk" N or
// "_blobs" N) and writes textured.csv into options.out_dir.
Status RunTexturedSuite(const SuiteOptions& options, int seeds, int threads, const TexturedBase& base,
                        SuiteResult* result);

}  // namespace nrmc
