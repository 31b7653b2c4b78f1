#include "runtime/rate_watch.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace nrmc::runtime {

RateWatch::RateWatch(std::string who, double rate_hz)
    : who_(std::move(who)), rate_hz_(rate_hz), window_ticks_(std::max(10, static_cast<int>(std::lround(rate_hz)))) {
  work_ns_.reserve(window_ticks_);
}

std::optional<std::string> RateWatch::Tick(bool slipped, int64_t work_ns, int64_t frame) {
  work_ns_.push_back(work_ns);
  if (slipped) {
    ++window_slips_;
    ++slips_;
  }
  if (static_cast<int>(work_ns_.size()) < window_ticks_) return std::nullopt;
  const int ticks = static_cast<int>(work_ns_.size());
  const int slips = window_slips_;
  std::nth_element(work_ns_.begin(), work_ns_.begin() + ticks / 2, work_ns_.end());
  const double median_ms = work_ns_[ticks / 2] * 1e-6;
  work_ns_.clear();
  window_slips_ = 0;
  const double frame_ms = 1e3 / rate_hz_;
  char line[400];
  if (slips * 10 >= ticks) {
    ++slipping_windows_;
    if (behind_) return std::nullopt;
    behind_ = true;
    std::snprintf(line, sizeof(line),
                  "%s: cannot keep %g Hz: %d of the %d frames before frame %lld came more than a frame late "
                  "(a tick's own work: median %.3f ms of the %.3f ms frame%s)",
                  who_.c_str(), rate_hz_, slips, ticks, static_cast<long long>(frame), median_ms, frame_ms,
                  median_ms > 0.8 * frame_ms ? "; the work alone fills the frame: a lower rate, or the image over "
                                               "shared memory (docs/design.md \"Shared memory\")"
                                             : "; starved of the CPU: see docs/design.md \"Real-time scheduling\"");
    return std::string(line);
  }
  if (behind_ && slips == 0) {
    behind_ = false;
    std::snprintf(line, sizeof(line), "%s: keeping %g Hz again at frame %lld", who_.c_str(), rate_hz_,
                  static_cast<long long>(frame));
    return std::string(line);
  }
  return std::nullopt;
}

}  // namespace nrmc::runtime
