// A run's configuration in core types (SimulationConfig) and the options of
// each stage derived from it: the one mapping that the in-process driver and
// the five nodes share (a node gets its SimulationConfig from its
// configuration file through config::ToSimulationConfig), so a field means
// the same in both worlds by construction (docs/design.md, "Stages").
#pragma once

#include <cstdint>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/control.h"
#include "core/depth.h"
#include "core/detect.h"
#include "core/feature_tracker.h"
#include "core/model_update.h"
#include "core/motion.h"
#include "core/render.h"
#include "core/stages/camera_world.h"
#include "core/stages/learner_stage.h"
#include "core/stages/predictor_stage.h"
#include "core/stages/servo_stage.h"
#include "core/stages/tracker_stage.h"
#include "core/status.h"
#include "core/update_trigger.h"

namespace nrmc {

struct SimulationConfig {
  ObjectConfig object;
  MotionConfig motion;
  Intrinsics camera;                         // the true camera
  Pose reference_pose = Pose::Identity();    // T_cw while learning
  Pose working_pose = Pose::Identity();      // T_cw where cancelling begins
  double frame_rate_hz = 100.0;
  double learn_seconds = 10.0;
  double cancel_seconds = 20.0;
  double settle_seconds = 2.0;               // excluded from the metric
  uint64_t seed = 1;                         // image noise; derived seeds elsewhere
  RenderOptions render;
  std::vector<Occlusion> occlusions;  // camera_sim.occlusion
  DetectOptions detect;
  TrackerOptions tracker;  // gates for 100 Hz; below 100 Hz the loop widens them by 100/rate
  TrackingMode tracking_mode = TrackingMode::kBlobs;  // feature_tracker.tracking.mode
  LkOptions lk;                                        // feature_tracker.tracking.lk (mode LK)
  LearnOptions learn;
  PhaseTrackerOptions phase;
  ManifoldDepthOptions manifold_depth;  // predictor.depth: parallax (default) or the paper's model depths
  bool fourier_ekf = false;             // predictor.method FOURIER_EKF: the baseline predicts
  FourierEkfOptions fourier;            // predictor.fourier_ekf
  ControlOptions control;
  DepthConfig depth;
  double intrinsics_error = 0.0;  // relative error of the K the controller and predictor use
  int delay_frames = 0;           // extra loop delay: a twist acts this many frames late
  double horizon_s = 0.0;         // time to the predicted appearance; 0: one frame + delay
  double late_window_s = 8.0;     // rho_late: over the last this-long of the cancelling window
  int detect_window_px = 0;       // > 0: detect in windows around the features (feature_tracker.detect.window_px)
  // The model update (predictor.update, manifold_learner.update): the
  // predictor's trigger asks, the learner updates. On by default, as in the
  // compose schema; it only fires on a persistent prediction error.
  bool update_enabled = true;
  // The schema's defaults (window_frames 0: one period of the model).
  UpdateTriggerOptions trigger{3.0, 1.5, 2.5, 0, 600, 5.0};
  ModelUpdateOptions model_update;              // rank and manifold: taken from `learn`
  int min_update_frames = 50, max_update_frames = 100000;
  double min_update_interval_s = 1;  // manifold_learner.update.min_interval_s
  bool record_trace = false;
};

// The stages' options for a run: the one mapping the in-process driver and
// the nodes share (a node gets its SimulationConfig from its configuration
// file through config::ToSimulationConfig).
WorldOptions WorldOptionsFor(const SimulationConfig& c);
TrackerStageOptions TrackerOptionsFor(const SimulationConfig& c);
LearnerStageOptions LearnerOptionsFor(const SimulationConfig& c);
// hold_for_update: lockstep (frames wait for an update's outcome).
PredictorStageOptions PredictorOptionsFor(const SimulationConfig& c, bool hold_for_update = true);
ServoStageOptions ServoOptionsFor(const SimulationConfig& c);

// Checks every field; the message names the field and the value.
Status ValidateSimulationConfig(const SimulationConfig& config);

}  // namespace nrmc
