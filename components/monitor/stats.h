// Statistics of nrmc-monitor: percentiles of latencies, and the rate of a
// topic from the arrival times of its samples (over a sliding window and
// over the whole run). Pure, no DDS; times are integers in nanoseconds of
// one clock (the monitor uses CLOCK_MONOTONIC for arrivals). Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

namespace nrmc::monitor {

// The p-quantile (p in [0, 1]) of `values` with linear interpolation between
// closest ranks (position p * (n - 1) in the sorted values, as numpy's
// default). NaN when empty; p is clamped to [0, 1].
double Percentile(std::vector<double> values, double p);

struct Distribution {
  size_t count = 0;
  double min = 0, p50 = 0, p99 = 0, max = 0, mean = 0;
};
// All of Distribution at once (one sort). count == 0: the rest is 0.
Distribution Summarize(std::vector<double> values);

// The rate of a sequence of arrivals and the spread of their intervals.
struct RateStats {
  size_t samples = 0;       // arrivals considered
  double rate_hz = 0;       // (samples - 1) / (last - first); 0 with fewer than 2 samples
  double span_s = 0;        // last - first
  double min_interval_s = 0, max_interval_s = 0;
  double mean_interval_s = 0, std_interval_s = 0;  // population standard deviation
};
// The statistics of sorted arrival times (ns).
RateStats ComputeRate(const std::vector<int64_t>& arrivals_ns);

// Arrivals of the last `window_s` seconds (the sliding window of hz).
class RateWindow {
 public:
  explicit RateWindow(double window_s);
  // One arrival at t_ns (non-decreasing).
  void Add(int64_t t_ns);
  // Forgets arrivals older than now_ns - window, then returns the statistics of the rest.
  RateStats Stats(int64_t now_ns);

 private:
  int64_t window_ns_;
  std::deque<int64_t> arrivals_;
};

// Every arrival of a run, summarised without keeping them: count, first,
// last, and the interval moments (Welford) and extremes.
class RateTotal {
 public:
  void Add(int64_t t_ns);
  RateStats Stats() const;
  size_t count() const { return count_; }

 private:
  size_t count_ = 0;
  int64_t first_ = 0, last_ = 0;
  double min_ = 0, max_ = 0, mean_ = 0, m2_ = 0;  // of the intervals, s
};

// Which frames of a periodic topic were seen (each sample carries its frame
// number): the first and last, and how many distinct frames in between
// arrived; samples of a frame not above the highest so far (a resend) do
// not count again.
class FrameCoverage {
 public:
  void Add(uint64_t frame);
  bool empty() const { return seen_ == 0; }
  uint64_t first() const { return first_; }
  uint64_t last() const { return last_; }
  uint64_t seen() const { return seen_; }
  // Frames in [first, last] never seen.
  uint64_t missing() const { return seen_ == 0 ? 0 : last_ - first_ + 1 - seen_; }

 private:
  uint64_t first_ = 0, last_ = 0, seen_ = 0;
};

}  // namespace nrmc::monitor
