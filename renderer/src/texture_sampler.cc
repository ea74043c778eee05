#include "texture_sampler.h"

#include <algorithm>
#include <cstring>

namespace egoexo::render_internal {
namespace {

Texture HalfSize(const Texture& src) {
  Texture dst;
  dst.width = std::max(1, src.width / 2);
  dst.height = std::max(1, src.height / 2);
  dst.rgb.resize(static_cast<size_t>(dst.width) * dst.height * 3);
  auto at = [&](int x, int y, int k) {
    return src.rgb[(static_cast<size_t>(std::min(y, src.height - 1)) * src.width +
                    std::min(x, src.width - 1)) *
                       3 +
                   k];
  };
  for (int y = 0; y < dst.height; ++y) {
    for (int x = 0; x < dst.width; ++x) {
      for (int k = 0; k < 3; ++k) {
        dst.rgb[(static_cast<size_t>(y) * dst.width + x) * 3 + k] =
            static_cast<uint8_t>((at(2 * x, 2 * y, k) + at(2 * x + 1, 2 * y, k) +
                                  at(2 * x, 2 * y + 1, k) + at(2 * x + 1, 2 * y + 1, k) + 2) /
                                 4);
      }
    }
  }
  return dst;
}

void AppendLevel(const Texture& tex, MipChain* chain) {
  MipChain::Level level;
  level.width = tex.width;
  level.height = tex.height;
  level.blocks_x = (tex.width + 3) / 4;
  level.offset = static_cast<uint32_t>(chain->texels.size());
  const int blocks_y = (tex.height + 3) / 4;
  chain->texels.resize(chain->texels.size() + static_cast<size_t>(level.blocks_x) * blocks_y * 16,
                       0);
  for (int y = 0; y < tex.height; ++y) {
    for (int x = 0; x < tex.width; ++x) {
      const uint8_t* p = &tex.rgb[(static_cast<size_t>(y) * tex.width + x) * 3];
      chain->texels[MipChain::Index(level, x, y)] = p[0] | (p[1] << 8) | (p[2] << 16);
    }
  }
  chain->levels.push_back(level);
}

inline float Clamp01(float x) { return std::min(1.0f, std::max(0.0f, x)); }

}  // namespace

std::vector<Texture> BuildMipLevels(const Texture& texture) {
  std::vector<Texture> levels{texture};
  while (levels.back().width > 1 || levels.back().height > 1) {
    levels.push_back(HalfSize(levels.back()));
  }
  return levels;
}

float TexelsPerMetre(const Mesh& mesh) {
  if (!mesh.texture || mesh.uvs.size() != mesh.positions.size()) return 0.0f;
  double world = 0, texels = 0;
  const size_t step = std::max<size_t>(1, mesh.triangles.size() / 1000);
  for (size_t t = 0; t < mesh.triangles.size(); t += step) {
    const auto& tri = mesh.triangles[t];
    world += (mesh.positions[tri[1]] - mesh.positions[tri[0]]).norm();
    texels += (mesh.uvs[tri[1]] - mesh.uvs[tri[0]])
                  .cwiseProduct(Eigen::Vector2f(mesh.texture->width, mesh.texture->height))
                  .norm();
  }
  return world > 0 ? static_cast<float>(texels / world) : 0.0f;
}

MipChain BuildMipChain(const Mesh& mesh) {
  MipChain chain;
  for (const Texture& level : BuildMipLevels(*mesh.texture)) AppendLevel(level, &chain);
  chain.texels_per_m = TexelsPerMetre(mesh);
  return chain;
}

int FloorLog2(float x) {
  if (!(x >= 1.0f)) return 0;
  uint32_t bits;
  std::memcpy(&bits, &x, sizeof(bits));
  return static_cast<int>((bits >> 23) & 0xFF) - 127;
}

Eigen::Vector3f SampleBilinear(const MipChain& chain, int level_index, float u, float v) {
  const MipChain::Level& l = chain.levels[level_index];
  // x, y >= -0.5, so truncating x + 1 is floor(x) + 1 without a libm call (the x86-64 baseline
  // has no rounding instruction, and floorf calls cost as much as the rest of the fetch).
  const float x = Clamp01(u) * l.width - 0.5f, y = Clamp01(v) * l.height - 0.5f;
  const int x0 = std::clamp(static_cast<int>(x + 1.0f) - 1, 0, l.width - 1);
  const int y0 = std::clamp(static_cast<int>(y + 1.0f) - 1, 0, l.height - 1);
  const int x1 = std::min(x0 + 1, l.width - 1), y1 = std::min(y0 + 1, l.height - 1);
  const float fx = Clamp01(x - x0), fy = Clamp01(y - y0);
  const float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
  const uint32_t* t = chain.texels.data();
  const uint32_t t00 = t[MipChain::Index(l, x0, y0)], t10 = t[MipChain::Index(l, x1, y0)],
                 t01 = t[MipChain::Index(l, x0, y1)], t11 = t[MipChain::Index(l, x1, y1)];
  auto channel = [&](int shift) {
    return w00 * ((t00 >> shift) & 0xFF) + w10 * ((t10 >> shift) & 0xFF) +
           w01 * ((t01 >> shift) & 0xFF) + w11 * ((t11 >> shift) & 0xFF);
  };
  return Eigen::Vector3f(channel(0), channel(8), channel(16)) * (1.0f / 255.0f);
}

}  // namespace egoexo::render_internal
