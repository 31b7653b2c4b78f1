// monitor/stats.h against analytic values: percentiles (linear
// interpolation between ranks), interval statistics of regular and
// alternating arrivals, the sliding window's edges, and the running total
// agreeing with the batch computation. No DDS.
#include "monitor/stats.h"

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace nrmc::monitor {
namespace {

constexpr int64_t kMs = 1000000;

TEST(MonitorStatsPercentileTest, LinearInterpolationBetweenRanks) {
  std::vector<double> v;
  for (int i = 101; i >= 1; --i) v.push_back(i);  // unsorted on purpose
  EXPECT_DOUBLE_EQ(Percentile(v, 0.5), 51);
  EXPECT_DOUBLE_EQ(Percentile(v, 0.99), 100);
  EXPECT_DOUBLE_EQ(Percentile(v, 0.0), 1);
  EXPECT_DOUBLE_EQ(Percentile(v, 1.0), 101);
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4}, 0.25), 1.75);  // position 0.75
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({7}, 0.99), 7);
  EXPECT_DOUBLE_EQ(Percentile({1, 2}, 2.0), 2) << "p clamps to 1";
  EXPECT_TRUE(std::isnan(Percentile({}, 0.5)));
}

TEST(MonitorStatsPercentileTest, SummarizeIsOneSortOfTheSame) {
  std::vector<double> v;
  for (int i = 0; i < 1000; ++i) v.push_back(i * 0.001);  // 0 .. 0.999
  const Distribution d = Summarize(v);
  EXPECT_EQ(d.count, 1000u);
  EXPECT_DOUBLE_EQ(d.min, 0);
  EXPECT_DOUBLE_EQ(d.max, 0.999);
  EXPECT_NEAR(d.p50, 0.4995, 1e-12);
  EXPECT_NEAR(d.p99, 0.98901, 1e-12);  // position 989.01
  EXPECT_NEAR(d.mean, 0.4995, 1e-12);
  EXPECT_EQ(Summarize({}).count, 0u);
}

TEST(MonitorStatsRateTest, RegularArrivals) {
  std::vector<int64_t> t;
  for (int i = 0; i <= 100; ++i) t.push_back(1000 + i * 10 * kMs);
  const RateStats r = ComputeRate(t);
  EXPECT_EQ(r.samples, 101u);
  EXPECT_NEAR(r.rate_hz, 100.0, 1e-9);
  EXPECT_NEAR(r.span_s, 1.0, 1e-12);
  EXPECT_NEAR(r.min_interval_s, 0.010, 1e-12);
  EXPECT_NEAR(r.max_interval_s, 0.010, 1e-12);
  EXPECT_NEAR(r.std_interval_s, 0.0, 1e-12);
}

TEST(MonitorStatsRateTest, AlternatingIntervalsHaveAnalyticSpread) {
  // 9 ms, 11 ms, 9 ms, ...: mean 10 ms, population std exactly 1 ms, 100 Hz.
  std::vector<int64_t> t = {0};
  for (int i = 0; i < 200; ++i) t.push_back(t.back() + (i % 2 ? 11 : 9) * kMs);
  const RateStats r = ComputeRate(t);
  EXPECT_NEAR(r.rate_hz, 100.0, 1e-9);
  EXPECT_NEAR(r.mean_interval_s, 0.010, 1e-12);
  EXPECT_NEAR(r.std_interval_s, 0.001, 1e-12);
  EXPECT_NEAR(r.min_interval_s, 0.009, 1e-12);
  EXPECT_NEAR(r.max_interval_s, 0.011, 1e-12);
}

TEST(MonitorStatsRateTest, TooFewSamplesHaveNoRate) {
  EXPECT_EQ(ComputeRate({}).rate_hz, 0);
  EXPECT_EQ(ComputeRate({5}).samples, 1u);
  EXPECT_EQ(ComputeRate({5}).rate_hz, 0);
  EXPECT_EQ(RateTotal{}.Stats().rate_hz, 0);
}

TEST(MonitorStatsRateTest, WindowKeepsTheLastSecondsOnly) {
  RateWindow w(1.0);
  // 3 s at 100 Hz, then 1 s at 50 Hz.
  int64_t t = 0;
  for (int i = 0; i < 300; ++i, t += 10 * kMs) w.Add(t);
  for (int i = 0; i < 50; ++i, t += 20 * kMs) w.Add(t);
  const int64_t last = t - 20 * kMs;  // 3.98 s
  const RateStats r = w.Stats(last);
  // Kept: arrivals >= 2.98 s: 2.98, 2.99 (100 Hz) and 3.00 .. 3.98 (50 Hz).
  EXPECT_EQ(r.samples, 52u);
  EXPECT_NEAR(r.rate_hz, 51 / 1.0, 1e-9);
  EXPECT_NEAR(r.min_interval_s, 0.010, 1e-12);
  EXPECT_NEAR(r.max_interval_s, 0.020, 1e-12);
  // Long after: empty window.
  EXPECT_EQ(w.Stats(last + 5000 * kMs).samples, 0u);
}

TEST(MonitorStatsRateTest, TotalAgreesWithTheBatchComputation) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int64_t> jitter(-3 * kMs, 3 * kMs);
  std::vector<int64_t> t;
  RateTotal total;
  int64_t now = 12345;
  for (int i = 0; i < 5000; ++i) {
    now += 10 * kMs + jitter(rng);
    t.push_back(now);
    total.Add(now);
  }
  const RateStats a = ComputeRate(t), b = total.Stats();
  EXPECT_EQ(a.samples, b.samples);
  EXPECT_NEAR(a.rate_hz, b.rate_hz, 1e-9);
  EXPECT_NEAR(a.span_s, b.span_s, 1e-12);
  EXPECT_NEAR(a.min_interval_s, b.min_interval_s, 1e-12);
  EXPECT_NEAR(a.max_interval_s, b.max_interval_s, 1e-12);
  EXPECT_NEAR(a.mean_interval_s, b.mean_interval_s, 1e-12);
  EXPECT_NEAR(a.std_interval_s, b.std_interval_s, 1e-9);
  // Intervals of 10 ms plus uniform jitter on [-3, 3] ms: std = 6 ms / sqrt(12) ~ 1.73 ms.
  EXPECT_NEAR(b.std_interval_s, 0.006 / std::sqrt(12.0), 0.0001);
  EXPECT_NEAR(b.rate_hz, 100.0, 0.5);
}

TEST(MonitorStatsFramesTest, CoverageCountsDistinctFramesAndGaps) {
  FrameCoverage c;
  EXPECT_TRUE(c.empty());
  EXPECT_EQ(c.missing(), 0u);
  for (uint64_t f : {100, 101, 101, 103, 104, 102, 110}) c.Add(f);  // a resend, a late 102, a gap
  EXPECT_EQ(c.first(), 100u);
  EXPECT_EQ(c.last(), 110u);
  EXPECT_EQ(c.seen(), 5u);  // 100, 101, 103, 104, 110 (102 came after 104)
  EXPECT_EQ(c.missing(), 6u);
}

}  // namespace
}  // namespace nrmc::monitor
