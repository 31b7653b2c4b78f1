// The judge of a run and its result: the residual, the passive residual and
// rho from ground truth, the prediction error, and the summary (JSON and
// text) that nrmc-simulate and camera-sim both write (docs/design.md,
// "Metric"). Each frame counts once. Not thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/json.h"
#include "core/motion.h"
#include "core/status.h"

namespace nrmc {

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
  // At AheadFrames (50, 150, 200 ms; core/stages/predictor_stage.h), the same way (0 where none came).
  std::vector<double> prediction_ahead_rms_px;
  double max_residual_px = 0;
  int limited_frames = 0, lost_feature_frames = 0, reacquisitions = 0;
  int rejected_observations = 0;          // frames the predictor could not use (mapping failed)
  int feedforward_skipped = 0;            // frames controlled by feedback alone (no usable prediction)
  // rho over parts of the metric window (RhoWindows): the last late_window_s,
  // and, when the motion changes, before the change and after its transition.
  double rho_late = 0;
  bool motion_changes = false;
  double rho_before_change = 0, rho_after_change = 0;
  int model_updates = 0;                  // versions after the first that reached the judge
  // In process only (RunSimulation; not in the summary): the largest distance
  // of a tracked feature from the true projection of its object point, over
  // every frame and feature (px): an id swap or a drifting track shows here.
  double max_track_error_px = 0;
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

// Loop counters the other stages keep; the judge reports them.
struct LoopCounters {
  int limited_frames = 0, lost_feature_frames = 0, feedforward_skipped = 0;  // servo
  int rejected_observations = 0, reacquisitions = 0;                         // predictor
};

class Judge {
 public:
  // `change`: the motion's change (MotionConfig::change), for the rho windows;
  // the model does not expose it. `motion` must outlive the judge.
  Judge(const MotionModel* motion, const Intrinsics& true_camera, const Pose& reference_pose, double rate_hz,
        double settle_s, double late_window_s, const MotionChange& change);
  // Frame k's residuals (the world calls it once per frame).
  void AddFrame(int64_t k, int64_t first_cancel, int64_t cancel_frames, double residual_px, double passive_px);
  // The prediction for frame `frame`: its reference-view appearance one frame ahead (normalised, 2N)
  // and, when given, AheadFrames(rate) frames ahead (2N x 3: the predictor's predicted_ahead).
  void AddPrediction(int64_t frame, int64_t first_cancel, const Eigen::VectorXd& predicted_reference,
                     const Eigen::MatrixXd& predicted_ahead = Eigen::MatrixXd());
  // The one-frame prediction error (pixels) of a prediction for `frame`,
  // counted or not (NaN when the truth cannot be projected).
  double PredictionError(int64_t frame, const Eigen::VectorXd& predicted_reference) const;
  // The same for an appearance `ahead` frames after `frame`.
  double PredictionError(int64_t frame, const Eigen::VectorXd& predicted, int ahead) const;
  // The model the predictor uses (k, energy, period); `version` > the last one counts an update.
  void SetModel(const AppearanceModel& model, uint32_t version, double t);
  uint32_t model_version() const { return model_version_; }
  int model_updates() const { return model_updates_; }
  double model_received_t() const { return model_t_; }
  int metric_frames() const { return metric_frames_; }
  // The run's result. Errors: no frame in the metric window.
  Result<SimulationResult> Summary(const std::string& mode, int64_t frames, int64_t learn_frames,
                                   int64_t cancel_frames, const LoopCounters& counters) const;

 private:
  const MotionModel* motion_;
  Intrinsics true_k_;
  Pose reference_pose_;
  double dt_, settle_s_, late_window_s_;
  MotionChange change_;
  SimulationResult model_part_;  // k, energies, period, fit
  double sum_r2_ = 0, sum_p2_ = 0, sum_e2_ = 0, max_residual_ = 0;
  int metric_frames_ = 0, predicted_frames_ = 0;
  std::vector<int> ahead_frames_;                  // AheadFrames(rate)
  std::vector<double> ahead_e2_;                   // per horizon
  std::vector<int> ahead_count_;
  std::optional<RhoWindows> windows_;
  uint32_t model_version_ = 0;
  int model_updates_ = 0;
  double model_t_ = 0;
};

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
