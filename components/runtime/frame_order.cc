#include "runtime/frame_order.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace nrmc::runtime {

std::optional<std::string> FrameOrder::Check(uint64_t frame, int64_t now_ns) {
  if (!last_) {
    accepted_ = 1;
    last_ = anchor_frame_ = frame;
    anchor_ns_ = now_ns;
    return std::nullopt;
  }
  if (frame == *last_) return std::nullopt;  // a repeat (a resend): the stage answers it from its cache
  if (frame < *last_)
    return "frame " + std::to_string(frame) + " is older than the last frame " + std::to_string(*last_) +
           " (replayed or out of order)";
  if (!realtime_) {
    if (frame == *last_ + 1) {
      Accept(frame);
      return std::nullopt;
    }
    return "frame " + std::to_string(frame) + " cannot be the next after frame " + std::to_string(*last_) +
           " (lockstep frames are contiguous)";
  }
  const double slack = Slack();
  const double reachable = Reachable(anchor_frame_, anchor_ns_, now_ns);
  if (static_cast<double>(frame) > reachable) {
    // A run of frames all ahead (see the header): the reference came from a late frame.
    if (ahead_ && frame > ahead_->last_frame &&
        static_cast<double>(frame) <= Reachable(ahead_->first_frame, ahead_->first_ns, now_ns)) {
      ahead_->last_frame = frame;
      ++ahead_->count;
    } else {
      ahead_ = AheadRun{frame, frame, now_ns, 1};
    }
    if (ahead_->count >= kAheadHoldFrames && now_ns - ahead_->first_ns >= kAheadHoldNs) {
      anchor_frame_ = ahead_->first_frame;
      anchor_ns_ = ahead_->first_ns;
      ahead_.reset();
      behind_since_ns_.reset();
      Accept(frame);
      return std::nullopt;
    }
    char why[200];
    std::snprintf(why, sizeof(why), "frame %llu is ahead of the clock (at most frame %.0f by now at %g Hz)",
                  static_cast<unsigned long long>(frame), std::floor(reachable), rate_hz_);
    return std::string(why);
  }
  ahead_.reset();  // a frame within the clock ends any run of frames ahead of it
  // Behind the clock by more than twice the slack: either this node was late (a
  // stall here: the frames queued meanwhile come in a burst, then on time again) or
  // the sender was (its schedule restarted from a later time: every frame stays
  // behind). Only the second moves the reference back, once the frames have been
  // behind for kBehindHoldNs: moving it to the first late frame of a burst made the
  // on-time frames after it look ahead of the clock and refused them for seconds
  // (hundreds of refusals in an hour's soak on a loaded machine).
  if (static_cast<double>(frame) + 2 * slack < reachable) {
    if (!behind_since_ns_) {
      behind_since_ns_ = now_ns;
    } else if (now_ns - *behind_since_ns_ >= kBehindHoldNs) {
      anchor_frame_ = frame;
      anchor_ns_ = now_ns;
      behind_since_ns_.reset();
    }
  } else {
    behind_since_ns_.reset();
  }
  Accept(frame);
  return std::nullopt;
}

void FrameOrder::Accept(uint64_t frame) {
  skipped_ += frame - *last_ - 1;
  ++accepted_;
  last_ = frame;
}

double FrameOrder::Reachable(uint64_t from_frame, int64_t from_ns, int64_t now_ns) const {
  const double elapsed_s = std::max(0.0, (now_ns - from_ns) * 1e-9);
  return static_cast<double>(from_frame) + elapsed_s * rate_hz_ * 1.01 + Slack();
}

}  // namespace nrmc::runtime
