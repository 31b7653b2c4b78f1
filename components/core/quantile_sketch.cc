#include "core/quantile_sketch.h"

#include <algorithm>
#include <cmath>

namespace nrmc {

QuantileSketch::QuantileSketch(double relative_error)
    : alpha_(relative_error),
      log_gamma_(std::log((1 + relative_error) / (1 - relative_error))),
      min_index_(static_cast<int>(std::ceil(std::log(kMinMagnitude) / log_gamma_))),
      max_index_(static_cast<int>(std::ceil(std::log(kMaxMagnitude) / log_gamma_))) {}

int QuantileSketch::Key(double v) const {
  const double m = std::fabs(v);
  if (m < kMinMagnitude) return 0;
  const int i = std::clamp(static_cast<int>(std::ceil(std::log(m) / log_gamma_)), min_index_, max_index_);
  const int key = i - min_index_ + 1;
  return v < 0 ? -key : key;
}

double QuantileSketch::Value(int key) const {
  if (key == 0) return 0.0;
  const int i = std::abs(key) - 1 + min_index_;
  const double gamma = std::exp(log_gamma_);
  const double v = 2 * std::exp(i * log_gamma_) / (gamma + 1);
  return key < 0 ? -v : v;
}

void QuantileSketch::Add(double v) {
  if (std::isnan(v)) return;
  ++counts_[Key(v)];
  min_ = count_ ? std::min(min_, v) : v;
  max_ = count_ ? std::max(max_, v) : v;
  ++count_;
}

double QuantileSketch::AtRank(int64_t rank) const {
  if (rank <= 0) return min_;
  if (rank >= count_ - 1) return max_;
  int64_t seen = 0;
  for (const auto& [key, n] : counts_) {
    seen += n;
    if (rank < seen) return std::clamp(Value(key), min_, max_);
  }
  return max_;
}

double QuantileSketch::Quantile(double p) const {
  if (count_ == 0) return 0.0;
  const double pos = std::clamp(p, 0.0, 1.0) * static_cast<double>(count_ - 1);
  const int64_t i = static_cast<int64_t>(pos);
  const double frac = pos - static_cast<double>(i);
  const double lo = AtRank(i);
  return frac > 0 && i + 1 < count_ ? lo * (1 - frac) + AtRank(i + 1) * frac : lo;
}

}  // namespace nrmc
