#include "core/update_trigger.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace nrmc {
namespace {

std::string Format(const char* fmt, double a, double b = 0, double c = 0) {
  char buf[200];
  std::snprintf(buf, sizeof(buf), fmt, a, b, c);
  return buf;
}

}  // namespace

Status ValidateUpdateTriggerOptions(const UpdateTriggerOptions& o) {
  if (!(o.threshold_px > 0) || !std::isfinite(o.threshold_px))
    return Status::InvalidArgument("update trigger: threshold_px must be > 0");
  if (!(o.rearm_px >= 0 && o.rearm_px < o.threshold_px))
    return Status::InvalidArgument("update trigger: rearm_px must be in [0, threshold_px)");
  if (o.window_frames < 1) return Status::InvalidArgument("update trigger: window_frames must be >= 1");
  if (o.request_frames < o.window_frames)
    return Status::InvalidArgument("update trigger: request_frames must be >= window_frames");
  if (!(o.cooldown_s >= 0)) return Status::InvalidArgument("update trigger: cooldown_s must be >= 0");
  if (!(o.relative_threshold >= 0) || !std::isfinite(o.relative_threshold))
    return Status::InvalidArgument("update trigger: relative_threshold must be >= 0");
  return Status::Ok();
}

UpdateTrigger::UpdateTrigger(UpdateTriggerOptions options) : options_(options) {}

const char* UpdateTrigger::StateName(State s) {
  switch (s) {
    case State::kArmed: return "armed";
    case State::kCollecting: return "collecting";
    case State::kInFlight: return "in flight";
    case State::kCooling: return "cooling down";
  }
  return "?";
}

double UpdateTrigger::windowed_error_px() const {
  return errors_.empty() ? 0.0 : std::sqrt(std::max(sum_e2_, 0.0) / errors_.size());
}

double UpdateTrigger::open_threshold_px() const {
  return std::max(options_.threshold_px, options_.relative_threshold * std::max(baseline_, 0.0));
}

double UpdateTrigger::close_threshold_px() const {
  return open_threshold_px() * options_.rearm_px / options_.threshold_px;
}

UpdateTrigger::Event UpdateTrigger::Observe(const Eigen::VectorXd& appearance, double t, double error_px) {
  last_t_ = t;
  if (error_px < 0 || !std::isfinite(error_px)) {
    errors_.clear();
    sum_e2_ = 0;
  } else {
    errors_.push_back(error_px);
    sum_e2_ += error_px * error_px;
    if (static_cast<int>(errors_.size()) > options_.window_frames) {
      sum_e2_ -= errors_.front() * errors_.front();
      errors_.pop_front();
    }
  }
  recent_.emplace_back(appearance, t);
  if (static_cast<int>(recent_.size()) > options_.window_frames) recent_.pop_front();
  const bool full = static_cast<int>(errors_.size()) == options_.window_frames;
  const double e = windowed_error_px();
  if (full && baseline_ < 0) {
    baseline_ = e;
    if (options_.relative_threshold > 0) {
      decision_ = Format("baseline prediction error %.3f px: an episode needs > %.3f px", e, open_threshold_px());
      return Event::kBaseline;
    }
  }

  switch (state_) {
    case State::kCooling:
      if (t < last_request_t_ + options_.cooldown_s) return Event::kNone;
      state_ = State::kArmed;
      if (full && e < baseline_) baseline_ = e;
      decision_ = Format("cool-down over (%.1f s after the last request): armed, error %.3f px, threshold %.3f px",
                         t - last_request_t_, e, open_threshold_px());
      return Event::kRearmed;
    case State::kArmed:
      if (!full || !(e > open_threshold_px())) return Event::kNone;
      state_ = State::kCollecting;
      ++episodes_;
      collected_.assign(recent_.begin(), recent_.end());
      decision_ = Format("prediction error %.3f px > %.3f px over %.0f frames: collecting frames for an update", e,
                         open_threshold_px(), options_.window_frames);
      return Event::kOpened;
    case State::kCollecting:
      collected_.emplace_back(appearance, t);
      if (!errors_.empty() && e < close_threshold_px()) {
        state_ = State::kArmed;
        collected_.clear();
        decision_ = Format("prediction error back to %.3f px < %.3f px: episode closed, nothing sent", e,
                           close_threshold_px());
        return Event::kClosed;
      }
      if (static_cast<int>(collected_.size()) < options_.request_frames) return Event::kNone;
      {
        const Eigen::Index d = collected_.front().first.size();
        const Eigen::Index m = static_cast<Eigen::Index>(collected_.size());
        batch_.resize(d, m);
        batch_times_.resize(m);
        for (Eigen::Index j = 0; j < m; ++j) {
          batch_.col(j) = collected_[j].first;
          batch_times_(j) = collected_[j].second;
        }
      }
      collected_.clear();
      state_ = State::kInFlight;
      last_request_t_ = t;
      ++requests_;
      decision_ = Format("requesting an update with %.0f frames (%.2f s), error %.3f px",
                         static_cast<double>(batch_.cols()), batch_times_(batch_times_.size() - 1) - batch_times_(0), e);
      return Event::kRequest;
    case State::kInFlight:
      return Event::kNone;
  }
  return Event::kNone;
}

void UpdateTrigger::Completed(bool ok, const std::string& what) {
  if (state_ != State::kInFlight) return;
  state_ = State::kCooling;
  decision_ = std::string(ok ? "update applied: " : "update failed: ") + what +
              Format("; cooling down for %.1f s", options_.cooldown_s);
}

}  // namespace nrmc
