// Shading of a whole 16-ray packet at once, in structure-of-arrays form, for the common case
// where every lane hit the same single-material mesh (the seabed, a cave wall, the pipe): the
// scalar per-pixel shader was two thirds of a frame (docs/BENCHMARKS.md). The same equations as
// the scalar path in embree_renderer.cc (Shading in renderer.h), lane by lane, in
// loops the compiler vectorises (an AVX2 clone is picked at run time where the CPU has it).
// Internal to renderer/.
#pragma once

#include <cstdint>
#include <vector>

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

// What the shader reads of one triangle, in one cache line: its vertex normals (mesh frame) and
// uvs. Read through the mesh's index and vertex arrays, a lane's hit touched up to 7 lines
// scattered over megabytes (the demo's seabed: 1.7 MB of normals, 1.1 MB of uvs): these loads
// were half of the packet shader's time.
struct alignas(64) TriangleRecord {
  float normal[3][3];  // per vertex
  float uv[3][2];      // per vertex (0 without uvs)
  float material;      // index into the mesh's materials (a small integer, exact as a float)
};

// The records of a mesh with vertex normals (packet_shadable meshes), one per triangle.
std::vector<TriangleRecord> BuildTriangleRecords(const Mesh& mesh);

// Everything a packet's shading reads, as plain arrays (no Eigen: vectorisable loops).
struct PacketScene {
  // The mesh that every lane hit.
  const TriangleRecord* triangles;  // per triangle
  const MipChain* mips;             // null: untextured (a textured mesh has one material)
  const float* materials;           // per material: albedo r, g, b (times the texture), emission
  float R_world_mesh[9];            // row-major, rotates normals to world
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

// The water's brightness along a unit ray with world z component `dir_z`: brighter toward the
// surface, darker toward the depths (the background, and the backscatter B, is water_rgb times
// this).
inline float WaterBrightness(float dir_z) { return 0.75f + 0.35f * dir_z; }

// The water seen by the lanes without hit[lane] (rays that hit nothing), into rgb[channel][lane].
void FillWater(const float water_rgb[3], const PacketRays& rays, const bool hit[16],
               float rgb[3][16]);

// Shades the 16 lanes into rgb[channel][lane] (linear, [0, 1] after clamping by the caller).
void ShadePacket(const PacketScene& scene, const PacketRays& rays, float rgb[3][16]);

}  // namespace egoexo::render_internal
