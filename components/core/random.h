// Counter-based random numbers: a value is a pure function of (seed, index),
// so a motion sampled at time t is reproducible whatever else was sampled
// before (unlike a stateful engine). SplitMix64 finaliser + Box-Muller.
#pragma once

#include <cmath>
#include <cstdint>

namespace nrmc {

inline uint64_t Mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Uniform in (0, 1), never 0 (safe for log).
inline double UniformAt(uint64_t seed, uint64_t index) {
  const uint64_t h = Mix64(seed ^ Mix64(index));
  return (static_cast<double>(h >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

// Standard normal at (seed, index).
inline double GaussianAt(uint64_t seed, uint64_t index) {
  const double u1 = UniformAt(seed, 2 * index);
  const double u2 = UniformAt(seed, 2 * index + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

}  // namespace nrmc
