// Deterministic randomness for the simulated LLM, the twin and the splits
// (here, with the simulated LLM, because serving links that part without the
// rest of common/data). std::shuffle and the
// std:: distributions are implementation-defined, so the same seed would give
// different splits on different standard libraries. std::mt19937_64 itself is
// fully specified; on top of it we use only the functions below.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <span>
#include <string_view>
#include <utility>

namespace grace::data {

using Rng = std::mt19937_64;

// Uniform integer in [0, n), n > 0: rejection sampling on the top of the
// 64-bit range (no modulo bias).
inline uint64_t UniformBelow(Rng& rng, uint64_t n) {
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;  // multiple of n
  uint64_t x;
  do {
    x = rng();
  } while (x >= limit);
  return x % n;
}

// Uniform double in [0, 1) from the top 53 bits.
inline double Uniform01(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

inline double UniformIn(Rng& rng, double lo, double hi) { return lo + (hi - lo) * Uniform01(rng); }

// Standard normal by Box-Muller (one value per call; simple and specified).
inline double Normal(Rng& rng) {
  double u1 = Uniform01(rng);
  while (u1 <= 0.0) u1 = Uniform01(rng);
  const double u2 = Uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

inline bool Bernoulli(Rng& rng, double p) { return Uniform01(rng) < p; }

// Fisher-Yates (Durstenfeld): for i = n-1 .. 1 swap v[i] with v[UniformBelow(i+1)].
template <typename T>
void Shuffle(std::span<T> v, Rng& rng) {
  for (size_t i = v.size(); i > 1; --i) {
    const size_t j = static_cast<size_t>(UniformBelow(rng, i));
    std::swap(v[i - 1], v[j]);
  }
}

// FNV-1a 64 over bytes, then a splitmix64 finaliser: a stable hash for
// seeding per-item noise (same on every platform).
inline uint64_t Mix64(uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
class StableHash {
 public:
  StableHash& Add(std::string_view s) {
    for (unsigned char c : s) h_ = (h_ ^ c) * 0x100000001b3ULL;
    h_ = (h_ ^ 0xff) * 0x100000001b3ULL;  // separator
    return *this;
  }
  StableHash& Add(uint64_t v) {
    for (int i = 0; i < 8; ++i) h_ = (h_ ^ ((v >> (8 * i)) & 0xff)) * 0x100000001b3ULL;
    return *this;
  }
  StableHash& Add(double d) {
    if (d == 0.0) d = 0.0;  // -0 and +0 hash alike
    uint64_t bits;
    static_assert(sizeof bits == sizeof d);
    __builtin_memcpy(&bits, &d, sizeof d);
    return Add(bits);
  }
  uint64_t value() const { return Mix64(h_); }

 private:
  uint64_t h_ = 0xcbf29ce484222325ULL;
};

}  // namespace grace::data
