#include "egoexo/sim/noise.h"

#include <cmath>

namespace egoexo::sim {

uint32_t Hash2(int32_t x, int32_t y, uint32_t seed) {
  // Murmur3-style finaliser over a combination of the inputs.
  uint32_t h = seed * 0x9E3779B1u ^ static_cast<uint32_t>(x) * 0x85EBCA77u ^
               static_cast<uint32_t>(y) * 0xC2B2AE3Du;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}

double ValueNoise(double x, double y, uint32_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy);
  const double tx = x - fx, ty = y - fy;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);  // smoothstep
  const double a = HashUnit(ix, iy, seed), b = HashUnit(ix + 1, iy, seed);
  const double c = HashUnit(ix, iy + 1, seed), d = HashUnit(ix + 1, iy + 1, seed);
  return (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy;
}

double Fbm(double x, double y, int octaves, uint32_t seed) {
  double sum = 0, amplitude = 1, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    // Rotate each octave a little so lattice axes do not line up.
    const double c = 0.8, s = 0.6;
    const double rx = c * x - s * y, ry = s * x + c * y;
    sum += amplitude * ValueNoise(rx, ry, seed + 101u * static_cast<uint32_t>(o));
    norm += amplitude;
    amplitude *= 0.5;
    x = 2.0 * rx + 17.3;
    y = 2.0 * ry - 5.1;
  }
  return sum / norm;
}

uint64_t Rng::Next() {
  uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace egoexo::sim
