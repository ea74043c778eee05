// Deterministic procedural noise for the synthetic world: the same seed gives the same world on
// every machine (integer hashing, no std::random distributions whose output is unspecified).
#pragma once

#include <cstdint>

namespace egoexo::sim {

// A well-mixed 32-bit hash of (x, y, seed).
uint32_t Hash2(int32_t x, int32_t y, uint32_t seed);
// Uniform in [0, 1) from a hash.
inline double HashUnit(int32_t x, int32_t y, uint32_t seed) {
  return Hash2(x, y, seed) * (1.0 / 4294967296.0);
}

// Value noise in [0, 1], smooth (C1), period 1 lattice.
double ValueNoise(double x, double y, uint32_t seed);
// Fractal sum of `octaves` value noises, each half the amplitude and twice the frequency of the
// last, normalised to [0, 1]. `x` and `y` in lattice units of the first octave.
double Fbm(double x, double y, int octaves, uint32_t seed);

// A small deterministic generator (SplitMix64) for placing objects.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next();
  double Uniform(double lo, double hi) {
    return lo + (hi - lo) * (Next() >> 11) * (1.0 / 9007199254740992.0);
  }

 private:
  uint64_t state_;
};

}  // namespace egoexo::sim
