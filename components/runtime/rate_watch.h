// Whether a fixed-rate source keeps its rate (docs/design.md, "Real-time
// scheduling"). camera-sim's tick is scheduled at frame 0's time + i dt; when a
// tick comes more than a frame late the schedule restarts from now (a slip). A
// source that cannot keep the rate (its render and write take longer than a
// frame, or it is starved of the CPU) slips on most ticks, and the run then
// fails far from the cause ("no model after 120 s", stale commands). This
// counts slips per window of one second of frames and says once when a window
// slips on 10 % of its ticks or more, with the median work per tick against the
// frame, and once when a whole window keeps the rate again.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace nrmc::runtime {

class RateWatch {
 public:
  RateWatch(std::string who, double rate_hz);
  // One tick: whether it slipped, how long its own work took, and its frame. Returns the
  // line to print when the source starts or stops falling behind, nothing otherwise.
  std::optional<std::string> Tick(bool slipped, int64_t work_ns, int64_t frame);
  int64_t slips() const { return slips_; }              // over the whole run
  int64_t slipping_windows() const { return slipping_windows_; }

 private:
  std::string who_;
  double rate_hz_;
  int window_ticks_;
  std::vector<int64_t> work_ns_;  // this window's
  int window_slips_ = 0;
  int64_t slips_ = 0, slipping_windows_ = 0;
  bool behind_ = false;
};

}  // namespace nrmc::runtime
