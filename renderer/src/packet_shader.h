// Shading of a whole 16-ray packet at once, in structure-of-arrays form, for the common case
// where every lane hit the same single-material mesh (the seabed, a cave wall, the pipe): the
// scalar per-pixel shader was two thirds of a frame (docs/BENCHMARKS.md). The same equations as
// the scalar path in embree_renderer.cc (Shading in renderer.h), lane by lane, in
// loops the compiler vectorises (an AVX2 clone is picked at run time where the CPU has it).
// Internal to renderer/.
#pragma once

#include <cstdint>

#include "texture_sampler.h"

namespace egoexo::render_internal {

// e^(-beta d) tabulated over distance: the water term without a libm call per pixel.
class Transmission {
 public:
  void Set(float beta_per_m);
  float operator()(float distance_m) const {
    if (!(distance_m < max_m_)) return 0.0f;  // also for a miss (infinity)
    const float x = distance_m * inv_step_;
    const int i = static_cast<int>(x);
    return table_[i] + (x - i) * (table_[i + 1] - table_[i]);
  }
  const float* table() const { return table_; }
  float max_m() const { return max_m_; }
  float inv_step() const { return inv_step_; }

 private:
  static constexpr int kEntries = 1024;
  float table_[kEntries + 1] = {};
  float max_m_ = 0, step_m_ = 1, inv_step_ = 1;
};

constexpr int kMaxPacketSpots = 4;

// Everything a packet's shading reads, as plain arrays (no Eigen: vectorisable loops).
struct PacketScene {
  // The mesh that every lane hit.
  const int* triangles;   // 3 vertex indices per triangle
  const float* normals;   // 3 per vertex, mesh frame
  const float* uvs;       // 2 per vertex (textured only)
  const MipChain* mips;   // null: untextured
  float R_world_mesh[9];  // row-major, rotates normals to world
  float albedo[3];        // material albedo (multiplies the texture)
  // Lighting (renderer.h Shading), world frame.
  float light_dir[3];  // normalised
  float ambient, diffuse, headlight;
  int num_spots;
  float spot_pos[kMaxPacketSpots][3], spot_axis[kMaxPacketSpots][3];
  float spot_cos_outer[kMaxPacketSpots], spot_inv_edge[kMaxPacketSpots];
  float spot_intensity[kMaxPacketSpots];
  float water[3];        // backscatter / background colour
  float beta_per_m;      // attenuation
  float max_distance_m;  // beyond: no light comes back (the Transmission table's range)
  float camera_origin[3];
  float metres_per_pixel_per_m;  // pixel footprint per metre of distance (mip level)
};

struct PacketRays {
  float u[16], v[16];    // barycentrics of the hit
  int prim[16];          // triangle
  float distance_m[16];  // to the hit
  float dir[3][16];      // unit ray directions, world frame
};

// Shades the 16 lanes into rgb[channel][lane] (linear, [0, 1] after clamping by the caller).
void ShadePacket(const PacketScene& scene, const PacketRays& rays, float rgb[3][16]);

}  // namespace egoexo::render_internal
