#include "monitor/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nrmc::monitor {
namespace {

// Quantile of already sorted values.
double SortedQuantile(const std::vector<double>& v, double p) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  p = std::clamp(p, 0.0, 1.0);
  const double pos = p * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  if (i + 1 >= v.size()) return v.back();
  const double frac = pos - static_cast<double>(i);
  return v[i] + (v[i + 1] - v[i]) * frac;
}

}  // namespace

double Percentile(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  return SortedQuantile(values, p);
}

Distribution Summarize(std::vector<double> values) {
  Distribution d;
  if (values.empty()) return d;
  std::sort(values.begin(), values.end());
  d.count = values.size();
  d.min = values.front();
  d.max = values.back();
  d.p50 = SortedQuantile(values, 0.5);
  d.p99 = SortedQuantile(values, 0.99);
  double sum = 0;
  for (double v : values) sum += v;
  d.mean = sum / static_cast<double>(values.size());
  return d;
}

RateStats ComputeRate(const std::vector<int64_t>& t) {
  RateStats s;
  s.samples = t.size();
  if (t.size() < 2) return s;
  s.span_s = static_cast<double>(t.back() - t.front()) * 1e-9;
  s.rate_hz = s.span_s > 0 ? static_cast<double>(t.size() - 1) / s.span_s : 0;
  double sum = 0, sum2 = 0;
  s.min_interval_s = std::numeric_limits<double>::infinity();
  s.max_interval_s = 0;
  for (size_t i = 1; i < t.size(); ++i) {
    const double dt = static_cast<double>(t[i] - t[i - 1]) * 1e-9;
    sum += dt;
    s.min_interval_s = std::min(s.min_interval_s, dt);
    s.max_interval_s = std::max(s.max_interval_s, dt);
  }
  const double n = static_cast<double>(t.size() - 1);
  s.mean_interval_s = sum / n;
  for (size_t i = 1; i < t.size(); ++i) {
    const double dt = static_cast<double>(t[i] - t[i - 1]) * 1e-9 - s.mean_interval_s;
    sum2 += dt * dt;
  }
  s.std_interval_s = std::sqrt(sum2 / n);
  return s;
}

RateWindow::RateWindow(double window_s) : window_ns_(static_cast<int64_t>(window_s * 1e9)) {}

void RateWindow::Add(int64_t t_ns) { arrivals_.push_back(t_ns); }

RateStats RateWindow::Stats(int64_t now_ns) {
  while (!arrivals_.empty() && arrivals_.front() < now_ns - window_ns_) arrivals_.pop_front();
  return ComputeRate(std::vector<int64_t>(arrivals_.begin(), arrivals_.end()));
}

void RateTotal::Add(int64_t t_ns) {
  if (count_ == 0) {
    first_ = last_ = t_ns;
    count_ = 1;
    return;
  }
  const double dt = static_cast<double>(t_ns - last_) * 1e-9;
  last_ = t_ns;
  ++count_;
  const size_t n = count_ - 1;  // intervals so far
  if (n == 1) {
    min_ = max_ = dt;
  } else {
    min_ = std::min(min_, dt);
    max_ = std::max(max_, dt);
  }
  const double delta = dt - mean_;
  mean_ += delta / static_cast<double>(n);
  m2_ += delta * (dt - mean_);
}

RateStats RateTotal::Stats() const {
  RateStats s;
  s.samples = count_;
  if (count_ < 2) return s;
  s.span_s = static_cast<double>(last_ - first_) * 1e-9;
  s.rate_hz = s.span_s > 0 ? static_cast<double>(count_ - 1) / s.span_s : 0;
  s.min_interval_s = min_;
  s.max_interval_s = max_;
  s.mean_interval_s = mean_;
  s.std_interval_s = std::sqrt(m2_ / static_cast<double>(count_ - 1));
  return s;
}

void FrameCoverage::Add(uint64_t frame) {
  if (seen_ == 0) {
    first_ = last_ = frame;
    seen_ = 1;
    return;
  }
  if (frame <= last_) return;
  last_ = frame;
  ++seen_;
}

}  // namespace nrmc::monitor
