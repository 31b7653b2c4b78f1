// The in-process driver: the five stages of core/stages (camera world and
// judge, tracker, learner, predictor with its update trigger, servo) composed
// in lockstep without any middleware: each frame goes world -> tracker ->
// learner / predictor -> servo -> world, and a model update is a direct call
// from the predictor's request to the learner. The nodes run the same stage
// objects over DDS, so the process graph computes what this computes
// (docs/design.md, "Stages"). Deterministic for a configuration (every
// random draw is keyed by the seed and the frame index).
//
// Run phases, metric and conventions: docs/design.md ("Run phases",
// "Metric"); the stages' headers say what each computes.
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
// (e.g. a feature lost for good, a point behind the camera), with the frame;
// a frame a node would drop with a counted warning stops the run here.
Result<SimulationResult> RunSimulation(const SimulationConfig& config);

}  // namespace nrmc
