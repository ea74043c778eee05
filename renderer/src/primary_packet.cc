#include "primary_packet.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace egoexo::render_internal {
namespace {

inline float Clamp01(float x) { return x < 0.0f ? 0.0f : (x > 1.0f ? 1.0f : x); }

// The byte of a linear [0, 1] value, rounded (clamped after scaling: the same bytes as
// Clamp01(x) * 255 + 0.5, in fewer vector instructions; a NaN gives 0).
inline uint32_t Byte(float x) {
  const float scaled = x * 255.0f + 0.5f;
  const float clamped = scaled > 0.0f ? (scaled < 255.5f ? scaled : 255.5f) : 0.0f;
  return static_cast<uint32_t>(static_cast<int32_t>(clamped));
}

}  // namespace

PinholeRays MakePinholeRays(const Isometry3& T_world_cam, const PinholeIntrinsics& K,
                            float max_distance_m) {
  const Eigen::Matrix3f R = T_world_cam.linear().cast<float>();
  const Eigen::Vector3f o = T_world_cam.translation().cast<float>();
  const Eigen::Vector3f dx = R.col(0) * static_cast<float>(1.0 / K.fx);
  const Eigen::Vector3f dy = R.col(1) * static_cast<float>(1.0 / K.fy);
  const Eigen::Vector3f d0 =
      R.col(2) - static_cast<float>(K.cx) * dx - static_cast<float>(K.cy) * dy;
  PinholeRays rays;
  for (int k = 0; k < 3; ++k) {
    rays.origin_world[k] = o[k];
    rays.dir_origin[k] = d0[k];
    rays.dir_dx[k] = dx[k];
    rays.dir_dy[k] = dy[k];
  }
  rays.max_distance_m = max_distance_m;
  return rays;
}

__attribute__((target_clones("arch=x86-64-v4", "avx2", "default"))) void MakePinholePacket(
    const PinholeRays& r, int px, int py, int x_end, int y_end, RTCRayHit16* packet,
    int valid[16]) {
  for (int i = 0; i < 16; ++i) {
    const int x = px + (i & 3), y = py + (i >> 2);
    valid[i] = (x < x_end && y < y_end) ? -1 : 0;
    const float xf = static_cast<float>(x), yf = static_cast<float>(y);
    // Unnormalised direction: Embree needs no unit vectors; tfar is in units of |dir|.
    const float dx = r.dir_origin[0] + xf * r.dir_dx[0] + yf * r.dir_dy[0];
    const float dy = r.dir_origin[1] + xf * r.dir_dx[1] + yf * r.dir_dy[1];
    const float dz = r.dir_origin[2] + xf * r.dir_dx[2] + yf * r.dir_dy[2];
    packet->ray.dir_x[i] = dx;
    packet->ray.dir_y[i] = dy;
    packet->ray.dir_z[i] = dz;
    packet->ray.org_x[i] = r.origin_world[0];
    packet->ray.org_y[i] = r.origin_world[1];
    packet->ray.org_z[i] = r.origin_world[2];
    packet->ray.tnear[i] = 0.0f;
    packet->ray.tfar[i] = r.max_distance_m / std::sqrt(dx * dx + dy * dy + dz * dz);
    packet->ray.time[i] = 0.0f;
    packet->ray.mask[i] = 0xFFFFFFFFu;
    packet->ray.id[i] = static_cast<unsigned>(i);
    packet->ray.flags[i] = 0;
    packet->hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    packet->hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
}

__attribute__((target_clones("arch=x86-64-v4", "avx2", "default"))) void PacketHitsToRays(
    const RTCRayHit16& packet, PacketRays* rays) {
  for (int i = 0; i < 16; ++i) {
    const float dx = packet.ray.dir_x[i], dy = packet.ray.dir_y[i], dz = packet.ray.dir_z[i];
    const float inv_len = 1.0f / std::sqrt(dx * dx + dy * dy + dz * dz);
    rays->dir[0][i] = dx * inv_len;
    rays->dir[1][i] = dy * inv_len;
    rays->dir[2][i] = dz * inv_len;
    const bool hit = packet.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
    rays->distance_m[i] =
        hit ? packet.ray.tfar[i] / inv_len : std::numeric_limits<float>::infinity();
    rays->u[i] = packet.hit.u[i];
    rays->v[i] = packet.hit.v[i];
    rays->prim[i] = static_cast<int>(packet.hit.primID[i]);
  }
}

__attribute__((target_clones("arch=x86-64-v4", "avx2", "default"))) void StorePacket(
    const float rgb[3][16], const bool write[16], int px, int py, ImageRgb8* out) {
  uint32_t packed[16];  // 0x00BBGGRR
  for (int i = 0; i < 16; ++i) {
    packed[i] = Byte(rgb[0][i]) | (Byte(rgb[1][i]) << 8) | (Byte(rgb[2][i]) << 16);
  }
  const int rows = std::min(4, out->height - py), cols = std::min(4, out->width - px);
  for (int y = 0; y < rows; ++y) {
    uint8_t* p = out->Pixel(px, py + y);
    const uint32_t* q = packed + 4 * y;
    if (cols == 4 && write[4 * y] && write[4 * y + 1] && write[4 * y + 2] && write[4 * y + 3]) {
      // The row's 4 pixels as 12 bytes: two stores.
      const uint64_t lo =
          q[0] | (static_cast<uint64_t>(q[1]) << 24) | (static_cast<uint64_t>(q[2]) << 48);
      const uint32_t hi = (q[2] >> 16) | (q[3] << 8);
      std::memcpy(p, &lo, 8);
      std::memcpy(p + 8, &hi, 4);
      continue;
    }
    for (int x = 0; x < cols; ++x) {
      if (write[4 * y + x]) std::memcpy(p + 3 * x, &q[x], 3);  // little-endian: R, G, B
    }
  }
}

void BlendPacket(const float rgb[3][16], const bool write[16], const bool hit[16],
                 const ImageRgb8& background, float opacity, int px, int py, ImageRgb8* out) {
  for (int i = 0; i < 16; ++i) {
    const int x = px + (i & 3), y = py + (i >> 2);
    if (!write[i] || x >= out->width || y >= out->height) continue;
    uint8_t* p = out->Pixel(x, y);
    const uint8_t* q = background.Pixel(x, y);
    for (int k = 0; k < 3; ++k) {
      p[k] = hit[i] ? static_cast<uint8_t>(opacity * Clamp01(rgb[k][i]) * 255.0f +
                                           (1.0f - opacity) * q[k] + 0.5f)
                    : q[k];
    }
  }
}

PixelRect ScreenRectOfBox(const Eigen::Vector3f& box_min_mesh, const Eigen::Vector3f& box_max_mesh,
                          const Isometry3& T_world_mesh, const Isometry3& T_world_cam,
                          const PinholeIntrinsics& K, float near_m) {
  const PixelRect whole{0, 0, K.width, K.height};
  const Eigen::Matrix4f T_cam_mesh = (T_world_cam.inverse() * T_world_mesh).matrix().cast<float>();
  float x0 = std::numeric_limits<float>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  int behind = 0;  // corners behind the camera (rays start at its centre, toward +z)
  bool near = false;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3f p_mesh((c & 1) ? box_max_mesh.x() : box_min_mesh.x(),
                                 (c & 2) ? box_max_mesh.y() : box_min_mesh.y(),
                                 (c & 4) ? box_max_mesh.z() : box_min_mesh.z());
    const Eigen::Vector3f p_cam =
        T_cam_mesh.topLeftCorner<3, 3>() * p_mesh + T_cam_mesh.topRightCorner<3, 1>();
    if (!(p_cam.z() > near_m)) {  // also NaN
      behind += p_cam.z() <= 0.0f;
      near = true;
      continue;
    }
    const float u = static_cast<float>(K.fx) * p_cam.x() / p_cam.z() + static_cast<float>(K.cx);
    const float v = static_cast<float>(K.fy) * p_cam.y() / p_cam.z() + static_cast<float>(K.cy);
    x0 = std::min(x0, u), x1 = std::max(x1, u), y0 = std::min(y0, v), y1 = std::max(y1, v);
  }
  if (behind == 8) return PixelRect{};  // a convex box wholly behind the camera: unseen
  if (near) return whole;
  // Pixel x's ray goes through u = x (the renderer's convention: no half-pixel offset), so
  // pixels floor(u_min) to ceil(u_max) may see the box; one more either way against rounding.
  auto clamp = [](float a, int hi) {
    return static_cast<int>(std::clamp(a, -1.0f, static_cast<float>(hi) + 1.0f));
  };
  PixelRect r;
  r.x0 = std::max(0, clamp(std::floor(x0), K.width) - 1);
  r.y0 = std::max(0, clamp(std::floor(y0), K.height) - 1);
  r.x1 = std::min(K.width, clamp(std::ceil(x1), K.width) + 2);
  r.y1 = std::min(K.height, clamp(std::ceil(y1), K.height) + 2);
  return r;
}

}  // namespace egoexo::render_internal
