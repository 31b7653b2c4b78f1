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
#include "core/control.h"
#include "core/depth.h"
#include "core/detect.h"
#include "core/feature_tracker.h"
#include "core/json.h"
#include "core/motion.h"
#include "core/render.h"
#include "core/status.h"
#include "core/view_predictor.h"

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
  DetectOptions detect;
  TrackerOptions tracker;  // gates for 100 Hz; below 100 Hz the loop widens them by 100/rate
  LearnOptions learn;
  PhaseTrackerOptions phase;
  ControlOptions control;
  DepthConfig depth;
  double intrinsics_error = 0.0;  // relative error of the K the controller and predictor use
  int delay_frames = 0;           // extra loop delay: a twist acts this many frames late
  bool compensate_delay = true;   // correct the error for twists still in flight
  double horizon_s = 0.0;         // time to the predicted appearance; 0: one frame + delay
  double late_window_s = 8.0;     // rho_late: over the last this-long of the cancelling window
  bool record_trace = false;
};

// Checks every field; the message names the field and the value.
Status ValidateSimulationConfig(const SimulationConfig& config);

struct FrameTrace {
  double t = 0;
  double residual_px = 0;
  double passive_px = 0;
  double prediction_error_px = 0;  // reference view, one frame ahead (NaN while learning)
  double phase = 0;
  Vector6d twist = Vector6d::Zero();
};

struct SimulationResult {
  std::string motion, mode;
  int frames = 0, learn_frames = 0, cancel_frames = 0, points = 0;
  int k = 0;
  std::vector<double> cumulative_energy;  // energy of the top 1, 2, ... components
  double energy_kept = 0;                 // of the k kept components
  double period_true_s = 0, period_estimated_s = 0;
  double manifold_fit_rms = 0;            // normalised units
  double residual_rms_px = 0, passive_rms_px = 0, ratio = 0, ratio_db = 0;
  double prediction_rms_px = 0;           // one frame ahead, reference view, cancelling window
  double max_residual_px = 0;
  int limited_frames = 0, lost_feature_frames = 0, reacquisitions = 0;
  int rejected_observations = 0;          // frames the predictor could not use (mapping failed)
  int feedforward_skipped = 0;            // frames controlled by feedback alone (no usable prediction)
  // rho over parts of the metric window (RhoWindows): the last late_window_s,
  // and, when the motion changes, before the change and after its transition.
  double rho_late = 0;
  bool motion_changes = false;
  double rho_before_change = 0, rho_after_change = 0;
  std::vector<FrameTrace> trace;          // when record_trace
};

// rho = RMS residual / RMS passive residual over parts of the cancelling
// window, accumulated frame by frame (the in-process driver and camera-sim
// judge the same way): `late` is [end - late_window_s, end); with a motion
// change at change_at_s (< 0: none), `before` is [metric start, change) and
// `after` is [change + transition, end). Frames before the metric start
// (cancel start + settle) count in none.
class RhoWindows {
 public:
  RhoWindows(double metric_start_t, double end_t, double late_window_s, const MotionChange& change);
  void Add(double t, double residual_px, double passive_px);
  // Writes rho_late, motion_changes, rho_before_change, rho_after_change (0 where a window is empty).
  void Fill(SimulationResult* r) const;

 private:
  struct Sums {
    double r2 = 0, p2 = 0;
    void Add(double r, double p) { r2 += r * r, p2 += p * p; }
    double Rho() const;
  };
  double start_, end_, late_from_, change_at_, after_from_;
  Sums late_, before_, after_;
};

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

// RMS over points of |a_i - b_i| (pixels in, pixels out).
double RmsDistance(const Eigen::Matrix2Xd& a, const Eigen::Matrix2Xd& b);
// The exact object-caused feature velocity (normalised units/s) averaged over
// [t0, t1] seen from a camera held at T_cw: midpoint rule on the motion's exact
// velocities, one step per dt. What the oracle mode feeds forward.
Eigen::VectorXd TrueFeatureVelocity(const MotionModel& motion, const Pose& T_cw, double t0, double t1, double dt);

// The summary as JSON (the keys the process graph's launcher also writes).
JsonObject SummaryJson(const SimulationResult& result);
// A readable multi-line summary.
std::string SummaryText(const SimulationResult& result);

}  // namespace nrmc
