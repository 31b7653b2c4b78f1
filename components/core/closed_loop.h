// The in-process closed-loop driver: motion -> camera -> render -> detect /
// track -> learn -> predict -> control -> camera, in lockstep and without any
// middleware. Deterministic for a configuration (every random draw is keyed
// by the seed and the frame index). It is the reference the distributed
// process graph must reproduce.
//
// Run phases: learn from the reference pose for learn_seconds; move to the
// working pose (the reference pose unless configured); capture s_d; cancel for
// cancel_seconds. The residual r(t) = sqrt(mean_i |s_i - s_d,i|^2) (pixels) is
// computed from the true projections; the passive residual from the same
// truth with the camera left where cancelling began; rho = RMS r / RMS
// r_passive over the window after settle_seconds (DESIGN.md §2).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/motion.h"
#include "core/stages/judge.h"
#include "core/stages/run_config.h"
#include "core/status.h"

namespace nrmc {

// The learning phase alone, as RunSimulation performs it: the model learned
// from the reference pose, the training appearances and the camera matrix the
// predictor believes in. Experiments use it to evaluate prediction open-loop.
struct Learning {
  AppearanceModel model;
  Eigen::MatrixXd appearances;  // 2N x M, reference view, normalised, as measured
  Intrinsics believed_camera;
  std::unique_ptr<MotionModel> motion;
  Eigen::Matrix3Xd mean_shape;  // the partial 3-D model
};
Result<Learning> LearnFromReference(const SimulationConfig& config);

// Runs the whole loop. Errors: invalid configuration, a failure in any stage
// (e.g. a feature lost for good, a point behind the camera), with the frame.
Result<SimulationResult> RunSimulation(const SimulationConfig& config);

}  // namespace nrmc
