#include "runtime/frame_order.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace nrmc::runtime {

std::optional<std::string> FrameOrder::Check(uint64_t frame, int64_t now_ns) {
  if (!last_) {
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
      last_ = frame;
      return std::nullopt;
    }
    return "frame " + std::to_string(frame) + " cannot be the next after frame " + std::to_string(*last_) +
           " (lockstep frames are contiguous)";
  }
  const double elapsed_s = std::max(0.0, (now_ns - anchor_ns_) * 1e-9);
  const double slack = std::max(2.0, 0.1 * rate_hz_);
  const double reachable = static_cast<double>(anchor_frame_) + elapsed_s * rate_hz_ * 1.01 + slack;
  if (static_cast<double>(frame) > reachable) {
    char why[200];
    std::snprintf(why, sizeof(why), "frame %llu is ahead of the clock (at most frame %.0f by now at %g Hz)",
                  static_cast<unsigned long long>(frame), std::floor(reachable), rate_hz_);
    return std::string(why);
  }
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
  last_ = frame;
  return std::nullopt;
}

}  // namespace nrmc::runtime
