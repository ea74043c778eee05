#include "packet_shader.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace egoexo::render_internal {

void Transmission::Set(float beta_per_m) {
  // Up to the distance where less than 0.1 % of the light is left; linear interpolation between
  // entries is accurate to ~1e-5.
  max_m_ = std::log(1000.0f) / std::max(beta_per_m, 1e-4f);
  step_m_ = max_m_ / (kEntries - 1);
  inv_step_ = 1.0f / step_m_;
  for (int i = 0; i <= kEntries; ++i) table_[i] = std::exp(-beta_per_m * i * step_m_);
}

std::vector<TriangleRecord> BuildTriangleRecords(const Mesh& mesh) {
  std::vector<TriangleRecord> records(mesh.triangles.size());
  const bool uvs = mesh.uvs.size() == mesh.positions.size();
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    TriangleRecord& r = records[t];
    r.material = mesh.material_ids.empty() ? 0.0f : static_cast<float>(mesh.material_ids[t]);
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.triangles[t][c];
      for (int k = 0; k < 3; ++k) r.normal[c][k] = mesh.normals[v][k];
      for (int k = 0; k < 2; ++k) r.uv[c][k] = uvs ? mesh.uvs[v][k] : 0.0f;
    }
  }
  return records;
}

namespace {

// 16 lanes in GCC's vector extension (AVX-512, two AVX2 or four SSE registers, per clone).
typedef float F16 __attribute__((vector_size(64)));
typedef int32_t I16 __attribute__((vector_size(64)));

// Value selects, not std::min/max (which return references: GCC will not vectorise a loop
// that picks between two addresses).
inline float Max(float a, float b) { return a > b ? a : b; }
inline float Min(float a, float b) { return a < b ? a : b; }
inline int MinI(int a, int b) { return a < b ? a : b; }
inline int ClampI(int x, int lo, int hi) { return x < lo ? lo : (x > hi ? hi : x); }
inline float Clamp01(float x) { return Min(1.0f, Max(0.0f, x)); }

// e^x for x <= 0, to ~2e-7 relative, in plain arithmetic the compiler vectorises (no libm call,
// no table): e^x = 2^(x log2 e) = 2^n 2^f, with 2^f by a degree-6 polynomial.
inline float ExpNeg(float x) {
  const float t = Max(x, -87.0f) * 1.44269504f;
  // Truncation (toward zero, t <= 0): f in (-1, 0], where the polynomial is as accurate.
  const int n = static_cast<int>(t);
  const float f = t - static_cast<float>(n);
  const float p =
      1.0f + f * (0.693147182f +
                  f * (0.240226507f +
                       f * (0.0555041087f +
                            f * (0.00961812911f + f * (0.00133335581f + f * 0.000154035304f)))));
  const int32_t bits = (n + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof(scale));
  return p * scale;
}

inline int FloorLog2Fast(float x) {  // as FloorLog2, branch-free
  int32_t bits;
  std::memcpy(&bits, &x, sizeof(bits));
  const int e = ((bits >> 23) & 0xFF) - 127;
  return x >= 1.0f ? e : 0;
}

}  // namespace

// Phases alternate: scalar loops gather what each lane needs (vertex attributes, texels), then
// straight-line loops over the 16 lanes do the arithmetic, which the compiler vectorises.
__attribute__((target_clones("arch=x86-64-v4", "avx2", "default"))) void ShadePacket(
    const PacketScene& s, const PacketRays& r, float rgb[3][16]) {
  // Gather and interpolate: the mesh-frame normal m and the uv at each lane's hit. A packet
  // usually hits few triangles (near the camera one covers many packets: the demo's seabed's are
  // ~25 px across at 2.5 m), so up to kGroups of them are read once each and interpolated for
  // their lanes in vector loops; lanes left over (far away, many small triangles) interpolate
  // their own in scalar code (a per-lane transpose through memory stalls the vector loads that
  // follow it, and AVX-512 gathers were no faster here).
  constexpr int kGroups = 2;
  // Far away every lane may hit a triangle of its own, whose record is rarely in cache: ask for
  // all 16 lines first, so that their loads overlap the work on the first groups.
  for (int i = 0; i < 16; ++i) __builtin_prefetch(&s.triangles[r.prim[i]]);
  // attr: the normal m (0-2), the uv (3-4), the material (5). The groups are written with GCC's
  // vector types: as plain loops with selects, GCC turned them back into branches and scalar
  // code.
  float attr[6][16];
  uint32_t todo = 0xFFFF;
  {
    F16 u, v, out[6] = {};
    I16 prims;
    std::memcpy(&u, r.u, sizeof(u));
    std::memcpy(&v, r.v, sizeof(v));
    std::memcpy(&prims, r.prim, sizeof(prims));
    const F16 w = 1.0f - u - v;
    for (int group = 0; group < kGroups && todo; ++group) {
      const int prim = r.prim[__builtin_ctz(todo)];
      const TriangleRecord& t = s.triangles[prim];
      const I16 mine = prims == prim;
      for (int k = 0; k < 5; ++k) {
        const float* a = k < 3 ? &t.normal[0][k] : &t.uv[0][k - 3];
        const int step = k < 3 ? 3 : 2;  // between the vertices' values
        const F16 value = w * a[0] + u * a[step] + v * a[2 * step];
        out[k] = mine ? value : out[k];
      }
      out[5] = mine ? F16{} + t.material : out[5];
      for (int i = 0; i < 16; ++i) todo &= ~(static_cast<uint32_t>(mine[i] != 0) << i);
    }
    std::memcpy(attr, out, sizeof(attr));
  }
  for (; todo; todo &= todo - 1) {
    const int i = __builtin_ctz(todo);
    const TriangleRecord& t = s.triangles[r.prim[i]];
    const float w = 1.0f - r.u[i] - r.v[i], u = r.u[i], v = r.v[i];
    for (int k = 0; k < 3; ++k)
      attr[k][i] = w * t.normal[0][k] + u * t.normal[1][k] + v * t.normal[2][k];
    for (int k = 0; k < 2; ++k) attr[3 + k][i] = w * t.uv[0][k] + u * t.uv[1][k] + v * t.uv[2][k];
    attr[5][i] = t.material;
  }
  // The lanes' materials: albedo and emission (self-lit: the light is the emission).
  float base[3][16], emission[16];
  bool one_material = true;
  for (int i = 1; i < 16; ++i) one_material &= attr[5][i] == attr[5][0];
  if (one_material) {
    const float* p = s.materials + 4 * static_cast<int>(attr[5][0]);
    for (int i = 0; i < 16; ++i) {
      for (int k = 0; k < 3; ++k) base[k][i] = p[k];
      emission[i] = p[3];
    }
  } else {
    for (int i = 0; i < 16; ++i) {
      const float* p = s.materials + 4 * static_cast<int>(attr[5][i]);
      for (int k = 0; k < 3; ++k) base[k][i] = p[k];
      emission[i] = p[3];
    }
  }
  // Normals: rotated to the world, normalised, turned toward the camera (two
  // sided). Then the light: ambient + downwelling + headlight.
  float n[3][16], light[16];
  const float* R = s.R_world_mesh;
  for (int i = 0; i < 16; ++i) {
    const float m0 = attr[0][i], m1 = attr[1][i], m2 = attr[2][i];
    const float q0 = R[0] * m0 + R[1] * m1 + R[2] * m2;
    const float q1 = R[3] * m0 + R[4] * m1 + R[5] * m2;
    const float q2 = R[6] * m0 + R[7] * m1 + R[8] * m2;
    const float inv = 1.0f / std::sqrt(q0 * q0 + q1 * q1 + q2 * q2);
    const float facing = q0 * r.dir[0][i] + q1 * r.dir[1][i] + q2 * r.dir[2][i];
    const float sign = facing > 0 ? -inv : inv;
    n[0][i] = q0 * sign;
    n[1][i] = q1 * sign;
    n[2][i] = q2 * sign;
    const float lambert =
        Max(0.0f, n[0][i] * s.light_dir[0] + n[1][i] * s.light_dir[1] + n[2][i] * s.light_dir[2]);
    const float head = Max(0.0f, -facing * sign);  // = -n.dir, n facing the camera
    light[i] = s.ambient + s.diffuse * lambert + s.headlight * head;
  }
  // Lamps: smooth-edged cones, inverse-square falloff, attenuated on the way.
  const float beta = s.beta_per_m;
  for (int l = 0; l < s.num_spots; ++l) {
    for (int i = 0; i < 16; ++i) {
      const float d0 = s.spot_pos[l][0] - (s.camera_origin[0] + r.dir[0][i] * r.distance_m[i]);
      const float d1 = s.spot_pos[l][1] - (s.camera_origin[1] + r.dir[1][i] * r.distance_m[i]);
      const float d2 = s.spot_pos[l][2] - (s.camera_origin[2] + r.dir[2][i] * r.distance_m[i]);
      const float dd = Max(d0 * d0 + d1 * d1 + d2 * d2, 1e-4f);
      const float inv_d = 1.0f / std::sqrt(dd);
      const float cos_axis =
          -(d0 * s.spot_axis[l][0] + d1 * s.spot_axis[l][1] + d2 * s.spot_axis[l][2]) * inv_d;
      const float t = Clamp01((cos_axis - s.spot_cos_outer[l]) * s.spot_inv_edge[l]);
      const float cone = t * t * (3 - 2 * t);
      const float lambert = Max(0.0f, (n[0][i] * d0 + n[1][i] * d1 + n[2][i] * d2) * inv_d);
      light[i] += s.spot_intensity[l] * cone * lambert * inv_d * inv_d * ExpNeg(-beta * dd * inv_d);
    }
  }
  // Albedo: the material's, times the texture at the mip level of the pixel's footprint.
  float albedo[3][16];
  if (s.mips) {
    const MipChain& chain = *s.mips;
    const int last = static_cast<int>(chain.levels.size()) - 1;
    float tu[16], tv[16], fx[16], fy[16];
    int level[16];
    for (int i = 0; i < 16; ++i) {
      tu[i] = Clamp01(attr[3][i]);
      tv[i] = Clamp01(attr[4][i]);
      level[i] = MinI(
          FloorLog2Fast(r.distance_m[i] * s.metres_per_pixel_per_m * chain.texels_per_m), last);
    }
    // Gather: the four texels of each lane's bilinear footprint.
    uint32_t t00[16], t10[16], t01[16], t11[16];
    const uint32_t* texels = chain.texels.data();
    for (int i = 0; i < 16; ++i) {
      const MipChain::Level& L = chain.levels[level[i]];
      const float x = tu[i] * L.width - 0.5f, y = tv[i] * L.height - 0.5f;
      // x, y >= -0.5: truncating x + 1 is floor(x) + 1.
      const int x0 = ClampI(static_cast<int>(x + 1.0f) - 1, 0, L.width - 1);
      const int y0 = ClampI(static_cast<int>(y + 1.0f) - 1, 0, L.height - 1);
      const int x1 = MinI(x0 + 1, L.width - 1), y1 = MinI(y0 + 1, L.height - 1);
      fx[i] = Clamp01(x - x0);
      fy[i] = Clamp01(y - y0);
      t00[i] = texels[MipChain::Index(L, x0, y0)];
      t10[i] = texels[MipChain::Index(L, x1, y0)];
      t01[i] = texels[MipChain::Index(L, x0, y1)];
      t11[i] = texels[MipChain::Index(L, x1, y1)];
    }
    for (int i = 0; i < 16; ++i) {
      const float w00 = (1 - fx[i]) * (1 - fy[i]), w10 = fx[i] * (1 - fy[i]);
      const float w01 = (1 - fx[i]) * fy[i], w11 = fx[i] * fy[i];
      for (int k = 0; k < 3; ++k) {
        const int sh = 8 * k;
        const float c = w00 * static_cast<float>((t00[i] >> sh) & 0xFF) +
                        w10 * static_cast<float>((t10[i] >> sh) & 0xFF) +
                        w01 * static_cast<float>((t01[i] >> sh) & 0xFF) +
                        w11 * static_cast<float>((t11[i] >> sh) & 0xFF);
        albedo[k][i] = base[k][i] * c * (1.0f / 255.0f);
      }
    }
  } else {
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < 16; ++i) albedo[k][i] = base[k][i];
    }
  }
  // Water: I = J e^(-beta d) + B (1 - e^(-beta d)); B brighter toward the surface.
  for (int i = 0; i < 16; ++i) {
    const float d = Min(r.distance_m[i], s.max_distance_m);  // a miss is at infinity
    const float tr = ExpNeg(-beta * d) * static_cast<float>(d < s.max_distance_m);
    const float bg = WaterBrightness(r.dir[2][i]);
    const float lit = emission[i] > 0.0f ? emission[i] : light[i];
    for (int k = 0; k < 3; ++k) {
      rgb[k][i] = tr * albedo[k][i] * lit + (1.0f - tr) * s.water[k] * bg;
    }
  }
}

__attribute__((target_clones("arch=x86-64-v4", "avx2", "default"))) void FillWater(
    const float water_rgb[3], const PacketRays& r, const bool hit[16], float rgb[3][16]) {
  for (int i = 0; i < 16; ++i) {
    const float bg = WaterBrightness(r.dir[2][i]);
    for (int k = 0; k < 3; ++k) rgb[k][i] = hit[i] ? rgb[k][i] : water_rgb[k] * bg;
  }
}

}  // namespace egoexo::render_internal
