#include "core/stages/servo_stage.h"

#include <algorithm>
#include <string>
#include <utility>

#include "core/camera.h"

namespace nrmc {

ServoStage::ServoStage(ServoStageOptions options)
    : options_(std::move(options)),
      in_flight_(static_cast<size_t>(std::max(0, options_.delay_frames)), Vector6d::Zero()) {}

bool ServoStage::needs_feedforward() const {
  return options_.control.mode == ControlMode::kPredictive || options_.control.mode == ControlMode::kOracle;
}

void ServoStage::SetDesired(const FeatureFrame& f) {
  if (!xy_desired_) xy_desired_ = f.Normalized();
}

std::optional<int64_t> ServoStage::oldest_waiting() const {
  if (waiting_.empty()) return std::nullopt;
  return waiting_.begin()->first;
}

Result<std::vector<TwistCommand>> ServoStage::OnFeatures(const FeatureFrame& f) {
  const int64_t k = static_cast<int64_t>(f.camera.frame);
  if (k == last_frame_ && last_) {
    TwistCommand again = *last_;
    again.resend = true;
    again.note.clear();
    again.warning.clear();
    return std::vector<TwistCommand>{std::move(again)};
  }
  if (k < last_frame_) return std::vector<TwistCommand>();
  // A frame counts once, even when re-sent while it waits.
  if (waiting_.count(k) == 0) lost_feature_frames_ += static_cast<uint32_t>(f.unmeasured);
  if (f.camera.phase != RunPhase::kCancelling || !needs_feedforward()) {
    std::vector<TwistCommand> out{Compute(f, nullptr)};
    NRMC_ASSIGN_OR_RETURN(std::vector<TwistCommand> more, Drain());
    for (TwistCommand& c : more) out.push_back(std::move(c));
    return out;
  }
  waiting_[k] = f;
  return Drain();
}

Result<std::vector<TwistCommand>> ServoStage::OnFeedforward(int64_t frame, Feedforward ff) {
  feedforward_[frame] = std::move(ff);
  return Drain();
}

Result<std::vector<TwistCommand>> ServoStage::ComputeWithoutFeedforward() {
  if (waiting_.empty()) return std::vector<TwistCommand>();
  auto f = waiting_.begin();
  if (feedforward_.count(f->first)) return Drain();
  const Feedforward none;
  std::vector<TwistCommand> out{Compute(f->second, &none)};
  waiting_.erase(f);
  NRMC_ASSIGN_OR_RETURN(std::vector<TwistCommand> more, Drain());
  for (TwistCommand& c : more) out.push_back(std::move(c));
  return out;
}

Result<std::vector<TwistCommand>> ServoStage::Drain() {
  std::vector<TwistCommand> out;
  while (!waiting_.empty()) {
    auto f = waiting_.begin();
    auto ff = feedforward_.find(f->first);
    if (ff == feedforward_.end()) break;  // in order: every later frame waits too
    out.push_back(Compute(f->second, &ff->second));
    waiting_.erase(f);
  }
  // Forget what can no longer be used.
  while (!feedforward_.empty() && feedforward_.begin()->first <= last_frame_) feedforward_.erase(feedforward_.begin());
  return out;
}

TwistCommand ServoStage::Compute(const FeatureFrame& f, const Feedforward* ff) {
  const int64_t k = static_cast<int64_t>(f.camera.frame);
  TwistCommand c;
  c.frame = f.camera.frame;
  c.t = f.camera.t;
  c.phase = f.camera.phase;
  c.cancelling = f.camera.phase == RunPhase::kCancelling;
  if (c.cancelling && !f.all_valid) {
    c.warning = "frame " + std::to_string(k) + ": a feature is lost; holding the camera";
  } else if (c.cancelling) {
    const Eigen::Matrix2Xd xy = f.Normalized();
    if (!xy_desired_ && k != f.camera.cancel_start) {
      // Started after cancelling began: s_d is the tracker's latched reference (SetDesired); hold until then.
      if (!waiting_for_desired_said_) {
        c.note = "cancelling since frame " + std::to_string(f.camera.cancel_start) + "; holding until s_d arrives";
        waiting_for_desired_said_ = true;
      }
      c.cancelling = false;
    } else if (!xy_desired_) {
      xy_desired_ = xy;
      c.note = "s_d captured at frame " + std::to_string(k) + " (" + ControlModeName(options_.control.mode) + ")";
    }
    if (xy_desired_) {
      ControlInput in;
      in.xy = xy;
      in.xy_desired = *xy_desired_;
      in.depth = f.camera.depth;
      // With an actuation delay the twists in flight move the camera before
      // this one acts: the error is taken where the features will be
      // (docs/design.md, "Actuation delay").
      const double dt = 1.0 / options_.rate_hz;
      for (const Vector6d& v : in_flight_) in.committed += v * dt;
      if (needs_feedforward()) {
        if (ff != nullptr && ff->usable) {
          in.feedforward = ff->velocity;
          if (ff->lead.size() > 0) in.object_lead = ff->lead;
          c.feedforward_used = true;
        } else {
          in.feedforward = Eigen::VectorXd::Zero(2 * f.px.cols());
          ++feedforward_skipped_;
        }
      }
      auto out = ComputeTwist(in, options_.control);
      if (!out.ok()) {
        c.warning = "frame " + std::to_string(k) + ": " + out.status().message();
      } else {
        c.velocity = out->twist;
        c.limited = out->limited;
        c.error_norm = out->error_norm;
        if (out->limited) ++limited_frames_;
      }
    }
  }
  // camera-sim delays every cancelling frame's twist, a hold's zero too: the
  // in-flight queue mirrors what it will apply (docs/design.md, "Actuation delay").
  if (f.camera.phase == RunPhase::kCancelling && !in_flight_.empty()) {
    in_flight_.push_back(c.velocity);
    in_flight_.pop_front();
  }
  c.feedforward_skipped = feedforward_skipped_;
  c.limited_frames = limited_frames_;
  c.lost_feature_frames = lost_feature_frames_;
  last_frame_ = k;
  last_ = c;
  return c;
}

}  // namespace nrmc
