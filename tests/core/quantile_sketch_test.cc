// QuantileSketch: the percentiles of a long stream within the stated relative
// error of the exact ones (sorted vector, numpy's interpolation), in memory
// that does not grow with the number of samples.
#include "core/quantile_sketch.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace nrmc {
namespace {

// The exact quantile, as camera-sim computed it from every sample before.
double Exact(const std::vector<double>& sorted, double p) {
  const double pos = p * static_cast<double>(sorted.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  return i + 1 < sorted.size() ? sorted[i] * (1 - (pos - i)) + sorted[i + 1] * (pos - i) : sorted[i];
}

TEST(QuantileSketchTest, EmptyAndSingle) {
  QuantileSketch s;
  EXPECT_EQ(s.count(), 0);
  EXPECT_EQ(s.Quantile(0.5), 0.0);
  EXPECT_EQ(s.buckets(), 0u);
  s.Add(0.25);
  EXPECT_EQ(s.count(), 1);
  EXPECT_EQ(s.min(), 0.25);
  EXPECT_EQ(s.max(), 0.25);
  EXPECT_EQ(s.Quantile(0.5), 0.25);  // clamped to [min, max]: exact
  s.Add(std::nan(""));
  EXPECT_EQ(s.count(), 1);
}

// A million latencies (lognormal around 0.3 ms, a tail to ~100 ms): every
// percentile within 0.5 % of the exact one, min/max/count exact, and the
// buckets bounded by the spread of the values, not by their number.
TEST(QuantileSketchTest, MillionSamplesWithinErrorInBoundedMemory) {
  std::mt19937_64 rng(7);
  std::lognormal_distribution<double> body(std::log(0.3), 0.5);
  std::exponential_distribution<double> tail(0.1);  // mean 10 ms
  QuantileSketch s;
  std::vector<double> all;
  all.reserve(1'000'000);
  size_t buckets_at_100k = 0;
  for (int i = 0; i < 1'000'000; ++i) {
    const double v = i % 100 == 0 ? std::min(100.0, 0.01 + tail(rng)) : std::clamp(body(rng), 0.01, 100.0);
    s.Add(v);
    all.push_back(v);
    if (i == 99'999) buckets_at_100k = s.buckets();
  }
  std::sort(all.begin(), all.end());
  EXPECT_EQ(s.count(), 1'000'000);
  EXPECT_EQ(s.min(), all.front());
  EXPECT_EQ(s.max(), all.back());
  for (double p : {0.0, 0.01, 0.1, 0.5, 0.9, 0.99, 0.999, 1.0}) {
    const double exact = Exact(all, p);
    EXPECT_LE(std::fabs(s.Quantile(p) - exact), s.relative_error() * exact + 1e-15) << "p = " << p;
  }
  // Values in [0.01, 100] ms: at most log_g(1e4) + 2 buckets (g = 1.005 / 0.995).
  const double log_g = std::log((1 + s.relative_error()) / (1 - s.relative_error()));
  const size_t bound = static_cast<size_t>(std::ceil(std::log(1e4) / log_g)) + 2;
  std::printf("[sketch] %zu buckets after 1e5 samples, %zu after 1e6 (bound %zu, max %zu)\n", buckets_at_100k,
              s.buckets(), bound, s.max_buckets());
  EXPECT_LE(s.buckets(), bound);
  EXPECT_LE(s.buckets(), s.max_buckets());
  EXPECT_EQ(s.max_buckets(), 5529u);
}

// Whatever comes (zero, negative latencies across hosts' clocks, absurd
// values), the buckets never exceed max_buckets().
TEST(QuantileSketchTest, AnyValuesStayWithinMaxBuckets) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> exponent(-12, 12);
  QuantileSketch s;
  for (int i = 0; i < 1'000'000; ++i) s.Add((i % 2 ? 1 : -1) * std::pow(10.0, exponent(rng)));
  s.Add(0.0);
  s.Add(1e300);
  s.Add(-1e300);
  EXPECT_LE(s.buckets(), s.max_buckets());
  EXPECT_EQ(s.min(), -1e300);
  EXPECT_EQ(s.max(), 1e300);
  // Negative and positive values keep their order.
  EXPECT_LT(s.Quantile(0.25), 0.0);
  EXPECT_GT(s.Quantile(0.75), 0.0);
}

TEST(QuantileSketchTest, NegativeAndZeroValuesWithinError) {
  QuantileSketch s;
  std::vector<double> all;
  for (int i = -500; i <= 500; ++i) {
    const double v = i * 0.01;  // -5 .. 5, zero included
    s.Add(v);
    all.push_back(v);
  }
  std::sort(all.begin(), all.end());
  for (double p : {0.1, 0.25, 0.5, 0.75, 0.9}) {
    const double exact = Exact(all, p);
    EXPECT_LE(std::fabs(s.Quantile(p) - exact), s.relative_error() * std::fabs(exact) + 1e-12) << "p = " << p;
  }
}

}  // namespace
}  // namespace nrmc
