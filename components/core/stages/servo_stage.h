// The servo stage: features (+ the object's feed-forward) -> twist.
//
// The IBVS law of core/control, V = -lambda L+ (s - s_d) - L+ s_obj', with
// s_d the features of the first cancelling frame (or, for a servo started
// after cancelling began, the latched s_d given to SetDesired; until then it
// holds). While not cancelling it commands a zero twist (hold). In predictive
// and oracle mode a cancelling frame's twist waits for that frame's
// feed-forward (OnFeedforward); the caller may give up waiting
// (ComputeWithoutFeedforward: feedback alone, counted). With an actuation
// delay the twists still in flight are corrected for (docs/design.md,
// "Actuation delay"). A repeated frame returns the cached twist. No transport.
// Not thread-safe.
#pragma once

#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/control.h"
#include "core/stages/frame.h"
#include "core/status.h"

namespace nrmc {

struct ServoStageOptions {
  ControlOptions control;
  double rate_hz = 100;
  int delay_frames = 0;  // twists act this many frames late
};

// The object's predicted (or true, for the oracle) feature motion for a frame.
struct Feedforward {
  bool usable = false;      // false: no usable prediction (feedback alone, counted)
  Eigen::VectorXd velocity; // 2N, s_obj' (normalised units per second)
  Eigen::VectorXd lead;     // 2N or empty: the object's displacement until the twist acts
};

struct TwistCommand {
  uint64_t frame = 0;
  double t = 0;
  RunPhase phase = RunPhase::kLearning;
  bool cancelling = false;      // false: hold (not cancelling, or waiting for s_d)
  Vector6d velocity = Vector6d::Zero();
  bool limited = false;
  bool feedforward_used = false;
  double error_norm = 0;
  // Running counts (cancelling frames): feedback alone, twists limited, unmeasured features.
  uint32_t feedforward_skipped = 0, limited_frames = 0, lost_feature_frames = 0;
  bool resend = false;
  std::string warning;  // non-empty: a counted warning (a feature lost, the control law failed); the twist holds
  std::string note;     // non-empty: a one-time message (s_d captured, waiting for s_d)
};

class ServoStage {
 public:
  explicit ServoStage(ServoStageOptions options);

  bool needs_feedforward() const;
  // The latched s_d (the tracker's first cancelling frame); the first one wins.
  void SetDesired(const FeatureFrame& f);
  bool has_desired() const { return xy_desired_.has_value(); }

  // A feature frame: its twist now (hold, feedback, a resend), or none while
  // it waits for its feed-forward (then also every later frame waits).
  Result<std::vector<TwistCommand>> OnFeatures(const FeatureFrame& f);
  // Frame `frame`'s feed-forward; returns the twists it completes (in order).
  Result<std::vector<TwistCommand>> OnFeedforward(int64_t frame, Feedforward ff);
  // The oldest waiting frame is computed with feedback alone (the realtime
  // servo's half-frame timeout), then any that can follow.
  Result<std::vector<TwistCommand>> ComputeWithoutFeedforward();
  // The oldest frame waiting for its feed-forward, if any.
  std::optional<int64_t> oldest_waiting() const;

 private:
  Result<std::vector<TwistCommand>> Drain();
  TwistCommand Compute(const FeatureFrame& f, const Feedforward* ff);

  ServoStageOptions options_;
  std::map<int64_t, FeatureFrame> waiting_;  // cancelling frames waiting for their feed-forward
  std::map<int64_t, Feedforward> feedforward_;
  std::optional<Eigen::Matrix2Xd> xy_desired_;
  std::deque<Vector6d> in_flight_;  // the last delay_frames twists (not acting yet)
  bool waiting_for_desired_said_ = false;
  int64_t last_frame_ = -1;
  uint32_t feedforward_skipped_ = 0, limited_frames_ = 0, lost_feature_frames_ = 0;
  std::optional<TwistCommand> last_;
};

}  // namespace nrmc
