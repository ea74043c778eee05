// Textures as the renderer samples them: box-filtered mip levels stored in 4x4-texel blocks of
// RGBA8 (64 bytes, one cache line), so that the four texels of a bilinear fetch almost always
// share a line. All levels live in one array, so a SIMD gather can reach any level.
// Internal to renderer/; immutable once built (any thread may sample).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "egoexo/common/mesh.h"

namespace egoexo::render_internal {

struct MipChain {
  struct Level {
    int width = 0, height = 0;  // texels
    int blocks_x = 0;           // 4x4 blocks per row
    uint32_t offset = 0;        // first texel of the level in `texels`
  };
  std::vector<Level> levels;
  std::vector<uint32_t> texels;  // per level: block-major, then row-major inside the block
  float texels_per_m = 0;        // level-0 texels per metre on the mesh (mean over triangles)

  static uint32_t Index(const Level& l, int x, int y) {
    return l.offset + (static_cast<uint32_t>(y >> 2) * l.blocks_x + (x >> 2)) * 16 + (y & 3) * 4 +
           (x & 3);
  }
};

// Builds the chain of `mesh.texture` (the mesh needs uvs to measure texels per metre).
MipChain BuildMipChain(const Mesh& mesh);

// The box-filtered levels of `texture`, level 0 first, down to 1x1 (each level max(1, n / 2) on a
// side, as OpenGL's mip chain). Both backends sample these, so their textures agree.
std::vector<Texture> BuildMipLevels(const Texture& texture);

// Level-0 texels per metre on the mesh's surface: the mean ratio of edge lengths in texels and in
// space over a sample of edges (0 without a texture or uvs). Sets the mip level of a footprint.
float TexelsPerMetre(const Mesh& mesh);

// floor(log2(x)) for x >= 1 from the float's exponent bits, 0 below 1 (no libm call).
int FloorLog2(float x);

// Bilinear sample of `level` at (u, v) in [0, 1], clamped to the edge; RGB in [0, 1].
Eigen::Vector3f SampleBilinear(const MipChain& chain, int level, float u, float v);

}  // namespace egoexo::render_internal
