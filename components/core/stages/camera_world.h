// The camera world and the judge: the simulated object and robot-mounted
// camera, and the run's metrics from ground truth.
//
// CameraWorld moves the object (core/motion), renders what the camera sees
// (core/render; render.mode TEXTURED: the textured surface of core/surface,
// whose points under the natural features chosen on the reference frame are
// then the object's points: docs/design.md, "Natural features"), gives each frame's camera state (pose, calibrated K, the
// depths of the partial 3-D model or the sensor), applies the twist of each
// frame (after delay_frames: an actuation delay) and walks the run's phases:
// LEARNING at the reference pose for learn_frames; then, once the model is
// there, CANCELLING from the working pose for cancel_frames (WAITING in
// between when it is not); then DONE (docs/design.md, "Run phases").
//
// The Judge computes, from the true projections, the residual
// r = sqrt(mean_i |s_i - s_d,i|^2) against s_d (the true projections at the
// first cancelling frame) and the passive residual (the camera left where
// cancelling began); rho = RMS r / RMS r_passive over the frames after
// settle_s (also per RhoWindows); the one-frame prediction error from the
// predictions it is shown. Each frame counts once, however often it is
// rendered (lockstep resends). No transport. Not thread-safe.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/appearance_model.h"
#include "core/depth.h"
#include "core/motion.h"
#include "core/render.h"
#include "core/stages/frame.h"
#include "core/surface.h"
#include "core/stages/judge.h"
#include "core/status.h"

namespace nrmc {

// An occluder: object point `point` is not rendered during [at_s, at_s + duration_s)
// (on the textured surface: a disc over it); the judge still sees it.
// docs/design.md, "Motion models" (Occlusion).
struct Occlusion {
  int point = 0;
  double at_s = 0, duration_s = 0.1;
};

struct WorldOptions {
  ObjectConfig object;
  MotionConfig motion;
  Intrinsics camera;  // the true camera
  Pose reference_pose = Pose::Identity();
  Pose working_pose = Pose::Identity();
  double rate_hz = 100;
  double learn_seconds = 10, cancel_seconds = 20, settle_seconds = 2, late_window_s = 8;
  uint64_t seed = 1;  // image noise (keyed by frame); the calibrated K from seed ^ 0x6b65
  RenderOptions render;
  std::vector<Occlusion> occlusions;
  DepthConfig depth;
  double intrinsics_error = 0;
  int delay_frames = 0;
  double horizon_s = 0;   // 0: one frame + delay (StageHorizon); for the oracle's feed-forward
  bool oracle = false;    // compute the true feed-forward for every cancelling frame
};

// One rendered frame.
struct WorldFrame {
  CameraFrame camera;
  cv::Mat image;
  Eigen::Matrix2Xd true_px;  // the object points' true projections (true K, this pose): the judge's truth
  double residual_px = 0, passive_px = 0;  // cancelling frames only
  Eigen::VectorXd oracle_feedforward, oracle_lead;  // cancelling frames, when oracle
  bool first_render = true;  // false: a resend of the same frame
};

class CameraWorld {
 public:
  static Result<std::unique_ptr<CameraWorld>> Make(const WorldOptions& options);

  // The partial 3-D model (the mean shape over the learning time, world frame).
  const Eigen::Matrix3Xd& object_model() const { return mean_shape_; }
  const Intrinsics& calibrated_camera() const { return calibrated_k_; }
  const MotionModel& motion() const { return *motion_; }

  // Renders the current frame as the camera sees it now.
  Result<WorldFrame> Render();

  enum class Step {
    kFrame,         // render the next frame
    kWaitForModel,  // learning is over and there is no model yet (lockstep: no frames; realtime: WAITING frames)
    kDone,          // the last cancelling frame is done
  };
  // Applies the current frame's twist (cancelling: after the delay) and moves
  // to the next frame; cancelling starts at the first frame after learning
  // when `have_model`.
  Step Advance(const Vector6d& twist, bool have_model);
  // The model came while waiting (lockstep): cancelling starts at the current frame.
  void StartCancelling();
  // s_d is the appearance of cancelling frame `frame` (the tracker's latched
  // reference: the first cancelling frame it saw), not necessarily of the first
  // cancelling frame (realtime: the tracker may not see it). The judge's residual
  // and passive are then measured from that frame's true projections and camera
  // pose. Refused (nothing changes) for a frame that is not a cancelling frame
  // rendered so far, or once the metric window (after settle_seconds) has begun.
  Status UseReferenceFrame(int64_t frame);
  int64_t reference_frame() const { return reference_frame_; }

  int64_t frame() const { return k_; }
  double t() const { return k_ * dt_; }
  RunPhase phase() const { return PhaseOf(k_); }
  RunPhase PhaseOf(int64_t k) const;
  int64_t first_cancel() const { return first_cancel_; }
  int64_t learn_frames() const { return learn_frames_; }
  int64_t cancel_frames() const { return cancel_frames_; }
  bool started_cancelling_now() const { return first_cancel_ == k_; }
  const Pose& pose() const { return T_; }
  // The twist the last Advance applied (the one delay_frames earlier).
  const Vector6d& applied() const { return applied_; }
  double dt() const { return dt_; }

  Judge& judge() { return *judge_; }
  const Judge& judge() const { return *judge_; }

 private:
  explicit CameraWorld(const WorldOptions& options);
  void BeginCancelling();
  bool Occluded(int point, double t) const;

  WorldOptions options_;
  std::unique_ptr<MotionModel> motion_;
  std::unique_ptr<SurfaceRenderer> surface_;  // render.mode TEXTURED
  Intrinsics true_k_, calibrated_k_;
  Eigen::Matrix3Xd mean_shape_;
  std::optional<DepthEstimator> depth_;
  std::unique_ptr<Judge> judge_;
  double dt_ = 0.01, horizon_s_ = 0.01;
  int64_t learn_frames_ = 0, cancel_frames_ = 0;
  int64_t k_ = 0, first_cancel_ = -1, last_rendered_ = -1;
  Pose T_, T_start_;
  Eigen::Matrix2Xd px_desired_true_;
  int64_t reference_frame_ = -1;   // the frame s_d is the appearance of (first_cancel_ until told otherwise)
  static constexpr size_t kMaxReferencePoses = 100000;  // 10 s at 10 kHz
  std::vector<Pose> cancel_poses_;  // the pose of each cancelling frame until the metric window (UseReferenceFrame)
  std::deque<Vector6d> in_flight_;
  Vector6d applied_ = Vector6d::Zero();
};

}  // namespace nrmc
