// Golden-section search: the 1-D minimiser used where a fit refines a scalar
// (the period, a phase offset) on a bracket where the cost is unimodal.
// Header-only, pure.
#pragma once

namespace nrmc {

inline constexpr double kGoldenRatioConjugate = 0.6180339887498949;

// The minimiser of f on [lo, hi] (f unimodal there) after `iterations` shrinks of the bracket.
template <typename F>
double GoldenMin(F f, double lo, double hi, int iterations) {
  constexpr double g = kGoldenRatioConjugate;
  double a = lo, b = hi;
  double x1 = b - g * (b - a), x2 = a + g * (b - a);
  double f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < iterations; ++i) {
    if (f1 < f2) {
      b = x2; x2 = x1; f2 = f1; x1 = b - g * (b - a); f1 = f(x1);
    } else {
      a = x1; x1 = x2; f1 = f2; x2 = a + g * (b - a); f2 = f(x2);
    }
  }
  return 0.5 * (a + b);
}

}  // namespace nrmc
