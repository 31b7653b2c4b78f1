// QuantileSketch: percentiles of a stream in bounded memory (docs/design.md,
// "Long runs"). A log-bucket histogram (DDSketch's mapping): a sample v with
// |v| in [kMinMagnitude, kMaxMagnitude] goes to bucket ceil(log_g |v|), g =
// (1 + a) / (1 - a), signed by v's sign; a bucket reports 2 g^i / (g + 1),
// within a relative error a of every value it holds. Smaller magnitudes
// (zero included) share one bucket reported as 0 (absolute error under
// kMinMagnitude); larger ones are clamped to the top bucket. count, min and
// max are exact.
//
// Error: Quantile(p) interpolates between the order statistics at ranks
// floor(p (n-1)) and the next, as a sorted vector would (numpy's default);
// each is within a relative error a (0.5 % by default) of the exact one, so
// the quantile is too when both have the same sign. Memory: at most
// max_buckets() counters (two signs of about log_g(kMaxMagnitude /
// kMinMagnitude) + 1 buckets, plus the small one: 5529 at a = 0.5 %),
// whatever the number of samples; samples spread over [lo, hi] use at most
// log_g(hi / lo) + 2 (924 for 0.01 .. 100 ms).
// Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>

namespace nrmc {

class QuantileSketch {
 public:
  static constexpr double kMinMagnitude = 1e-6, kMaxMagnitude = 1e6;
  // relative_error in (0, 0.5).
  explicit QuantileSketch(double relative_error = 0.005);
  void Add(double v);  // NaN is ignored
  int64_t count() const { return count_; }
  double min() const { return count_ ? min_ : 0.0; }
  double max() const { return count_ ? max_ : 0.0; }
  // p in [0, 1] (clamped); 0 when empty. Quantile(0) == min(), Quantile(1) == max().
  double Quantile(double p) const;
  double relative_error() const { return alpha_; }
  size_t buckets() const { return counts_.size(); }  // non-empty buckets: the memory in use
  size_t max_buckets() const { return static_cast<size_t>(2 * (max_index_ - min_index_ + 1) + 1); }

 private:
  int Key(double v) const;                 // 0: the small bucket; +-(index - min_index_ + 1) otherwise
  double Value(int key) const;             // the bucket's representative
  double AtRank(int64_t rank) const;       // the approximate order statistic, clamped to [min, max]
  double alpha_, log_gamma_;
  int min_index_, max_index_;
  std::map<int, int64_t> counts_;          // key -> samples (ordered as the values)
  int64_t count_ = 0;
  double min_ = 0, max_ = 0;
};

}  // namespace nrmc
