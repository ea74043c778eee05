// Embree 3 backend: one Embree scene per mesh, instanced into a top-level scene so that moving a
// mesh (the ROV) is a transform update, not a BVH rebuild. Rays are traced in 4x4 packets
// (rtcIntersect16: 3-5x faster than rtcIntersect1 here, DESIGN.md "What this machine can do").
#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/renderer/renderer.h"

namespace egoexo {

void RendererOptions::Check() const {
  if (num_threads < 0 || num_threads > 256) {
    throw InputError("renderer threads must be within [0, 256] (0 = all), got " +
                     std::to_string(num_threads));
  }
  if (tile_px < 4 || tile_px % 4 != 0 || tile_px > 256) {
    throw InputError("renderer tile size must be a multiple of 4 within [4, 256], got " +
                     std::to_string(tile_px));
  }
}

namespace {

constexpr int kPacket = 4;  // 4x4 = 16 rays per rtcIntersect16

// A texture level stored in 4x4-texel blocks of RGBA8 (64 bytes, one cache line), so that the
// four texels of a bilinear fetch almost always share a line: row-major RGB8 made texture
// fetches the largest cost of shading (cache misses over a 12 MB texture).
struct TiledLevel {
  int width = 0, height = 0;  // texels
  int blocks_x = 0;
  std::vector<uint32_t> texels;  // block-major, then row-major inside the block

  uint32_t At(int x, int y) const {
    return texels[(static_cast<size_t>(y >> 2) * blocks_x + (x >> 2)) * 16 + (y & 3) * 4 + (x & 3)];
  }
};

TiledLevel Tile(const Texture& tex) {
  TiledLevel level;
  level.width = tex.width;
  level.height = tex.height;
  level.blocks_x = (tex.width + 3) / 4;
  const int blocks_y = (tex.height + 3) / 4;
  level.texels.assign(static_cast<size_t>(level.blocks_x) * blocks_y * 16, 0);
  for (int y = 0; y < tex.height; ++y) {
    for (int x = 0; x < tex.width; ++x) {
      const uint8_t* p = &tex.rgb[(static_cast<size_t>(y) * tex.width + x) * 3];
      level.texels[(static_cast<size_t>(y >> 2) * level.blocks_x + (x >> 2)) * 16 + (y & 3) * 4 +
                   (x & 3)] = p[0] | (p[1] << 8) | (p[2] << 16);
    }
  }
  return level;
}

// Box-filtered mip levels of a texture, tiled; level 0 is the texture itself.
struct MipChain {
  std::vector<TiledLevel> levels;
  float texels_per_m = 0;  // level-0 texels per metre on the mesh (mean over triangles)
};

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

MipChain BuildMips(const Mesh& mesh) {
  MipChain chain;
  Texture level = *mesh.texture;
  chain.levels.push_back(Tile(level));
  while (level.width > 1 || level.height > 1) {
    level = HalfSize(level);
    chain.levels.push_back(Tile(level));
  }
  // World metres per texel: ratio of edge lengths in space and in texels, over a sample of edges.
  double world = 0, texels = 0;
  const size_t step = std::max<size_t>(1, mesh.triangles.size() / 1000);
  for (size_t t = 0; t < mesh.triangles.size(); t += step) {
    const auto& tri = mesh.triangles[t];
    world += (mesh.positions[tri[1]] - mesh.positions[tri[0]]).norm();
    texels += (mesh.uvs[tri[1]] - mesh.uvs[tri[0]])
                  .cwiseProduct(Eigen::Vector2f(mesh.texture->width, mesh.texture->height))
                  .norm();
  }
  chain.texels_per_m = world > 0 ? static_cast<float>(texels / world) : 0.0f;
  return chain;
}

inline float Clamp01(float x) { return std::min(1.0f, std::max(0.0f, x)); }

// floor(log2(x)) for x >= 1 from the float's exponent bits, 0 below 1 (no libm call).
inline int FloorLog2(float x) {
  if (!(x >= 1.0f)) return 0;
  uint32_t bits;
  std::memcpy(&bits, &x, sizeof(bits));
  return static_cast<int>((bits >> 23) & 0xFF) - 127;
}

// e^(-beta d) tabulated over distance: the fog term without a libm call per pixel.
class Transmission {
 public:
  void Set(float beta_per_m) {
    // Up to the distance where less than 0.1 % of the light is left; linear interpolation
    // between entries is accurate to ~1e-5.
    max_m_ = std::log(1000.0f) / std::max(beta_per_m, 1e-4f);
    step_m_ = max_m_ / (kEntries - 1);
    inv_step_ = 1.0f / step_m_;
    for (int i = 0; i < kEntries; ++i) table_[i] = std::exp(-beta_per_m * i * step_m_);
  }
  float operator()(float distance_m) const {
    if (!(distance_m < max_m_)) return 0.0f;  // also for a miss (infinity)
    const float x = distance_m * inv_step_;
    const int i = static_cast<int>(x);
    return table_[i] + (x - i) * (table_[i + 1] - table_[i]);
  }

 private:
  static constexpr int kEntries = 1024;
  float table_[kEntries + 1] = {};
  float max_m_ = 0, step_m_ = 1, inv_step_ = 1;
};

Eigen::Vector3f SampleBilinear(const TiledLevel& tex, float u, float v) {
  // Clamp to the edge; texel centres at (i + 0.5) / size.
  // x, y >= -0.5, so truncating x + 1 is floor(x) + 1 without a libm call (the x86-64 baseline
  // has no rounding instruction, and floorf calls cost as much as the rest of the fetch).
  const float x = Clamp01(u) * tex.width - 0.5f, y = Clamp01(v) * tex.height - 0.5f;
  const int x0 = std::clamp(static_cast<int>(x + 1.0f) - 1, 0, tex.width - 1);
  const int y0 = std::clamp(static_cast<int>(y + 1.0f) - 1, 0, tex.height - 1);
  const int x1 = std::min(x0 + 1, tex.width - 1), y1 = std::min(y0 + 1, tex.height - 1);
  const float fx = Clamp01(x - x0), fy = Clamp01(y - y0);
  const float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
  const uint32_t t00 = tex.At(x0, y0), t10 = tex.At(x1, y0), t01 = tex.At(x0, y1),
                 t11 = tex.At(x1, y1);
  auto channel = [&](int shift) {
    return w00 * ((t00 >> shift) & 0xFF) + w10 * ((t10 >> shift) & 0xFF) +
           w01 * ((t01 >> shift) & 0xFF) + w11 * ((t11 >> shift) & 0xFF);
  };
  return Eigen::Vector3f(channel(0), channel(8), channel(16)) * (1.0f / 255.0f);
}

struct Instance {
  std::shared_ptr<const Mesh> mesh;
  std::shared_ptr<const MipChain> mips;        // textured meshes only
  RTCScene scene = nullptr;                    // the mesh's own BVH
  unsigned geom_id = RTC_INVALID_GEOMETRY_ID;  // its instance in the top-level scene
  Eigen::Matrix3f R_world_mesh = Eigen::Matrix3f::Identity();  // rotates normals to world
  std::vector<Eigen::Vector3f> face_normals;  // mesh frame, used when the mesh has no normals
  bool visible = true;
};

class EmbreeRenderer final : public Renderer {
 public:
  explicit EmbreeRenderer(const RendererOptions& options)
      : options_(options),
        arena_(options.num_threads > 0 ? options.num_threads : tbb::task_arena::automatic) {
    options_.Check();
    device_ = rtcNewDevice(nullptr);
    if (!device_) {
      throw InputError("Embree could not start (rtcNewDevice failed, error " +
                       std::to_string(rtcGetDeviceError(nullptr)) + ")");
    }
    top_ = rtcNewScene(device_);
    rtcSetSceneFlags(top_, RTC_SCENE_FLAG_DYNAMIC);
    rtcSetSceneBuildQuality(top_, RTC_BUILD_QUALITY_LOW);
    transmission_.Set(shading_.beta_per_m);
  }

  ~EmbreeRenderer() override {
    for (auto& inst : instances_) rtcReleaseScene(inst.scene);
    rtcReleaseScene(top_);
    rtcReleaseDevice(device_);
  }

  int AddMesh(std::shared_ptr<const Mesh> mesh, const Isometry3& T_world_mesh) override {
    EGOEXO_CHECK(mesh != nullptr);
    Instance inst;
    inst.mesh = mesh;
    inst.scene = rtcNewScene(device_);
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                3 * sizeof(float), mesh->positions.size()));
    for (size_t i = 0; i < mesh->positions.size(); ++i) {
      for (int k = 0; k < 3; ++k) vertices[3 * i + k] = mesh->positions[i][k];
    }
    auto* indices = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(unsigned), mesh->triangles.size()));
    for (size_t i = 0; i < mesh->triangles.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        const int vi = mesh->triangles[i][k];
        EGOEXO_CHECK(vi >= 0 && static_cast<size_t>(vi) < mesh->positions.size());
        indices[3 * i + k] = static_cast<unsigned>(vi);
      }
    }
    rtcCommitGeometry(geom);
    rtcAttachGeometry(inst.scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(inst.scene);

    if (mesh->texture && mesh->uvs.size() == mesh->positions.size() && !mesh->triangles.empty()) {
      inst.mips = std::make_shared<const MipChain>(BuildMips(*mesh));
    }
    if (mesh->normals.size() != mesh->positions.size()) {
      inst.face_normals.reserve(mesh->triangles.size());
      for (const auto& t : mesh->triangles) {
        inst.face_normals.push_back((mesh->positions[t[1]] - mesh->positions[t[0]])
                                        .cross(mesh->positions[t[2]] - mesh->positions[t[0]])
                                        .normalized());
      }
    }
    RTCGeometry instance = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(instance, inst.scene);
    inst.geom_id = rtcAttachGeometry(top_, instance);
    rtcReleaseGeometry(instance);
    const int handle = static_cast<int>(instances_.size());
    if (geom_to_instance_.size() <= inst.geom_id) geom_to_instance_.resize(inst.geom_id + 1, -1);
    geom_to_instance_[inst.geom_id] = handle;
    instances_.push_back(std::move(inst));
    SetMeshPose(handle, T_world_mesh);
    return handle;
  }

  void SetMeshPose(int handle, const Isometry3& T_world_mesh) override {
    EGOEXO_CHECK(handle >= 0 && static_cast<size_t>(handle) < instances_.size());
    Instance& inst = instances_[handle];
    const Eigen::Matrix<float, 3, 4> m = T_world_mesh.matrix().topRows<3>().cast<float>();
    RTCGeometry geom = rtcGetGeometry(top_, inst.geom_id);
    rtcSetGeometryTransform(geom, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, m.data());
    rtcCommitGeometry(geom);
    inst.R_world_mesh = m.leftCols<3>();
    dirty_ = true;
  }

  void SetMeshVisible(int handle, bool visible) override {
    EGOEXO_CHECK(handle >= 0 && static_cast<size_t>(handle) < instances_.size());
    Instance& inst = instances_[handle];
    if (inst.visible == visible) return;
    RTCGeometry geom = rtcGetGeometry(top_, inst.geom_id);
    if (visible)
      rtcEnableGeometry(geom);
    else
      rtcDisableGeometry(geom);
    inst.visible = visible;
    dirty_ = true;
  }

  void SetShading(const Shading& shading) override {
    shading_ = shading;
    transmission_.Set(shading.beta_per_m);
  }

  std::string name() const override { return "embree"; }

  std::optional<float> Intersect(const Eigen::Vector3f& origin_world,
                                 const Eigen::Vector3f& dir_world) override {
    CommitIfDirty();
    const Eigen::Vector3f d = dir_world.normalized();
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh{};
    rh.ray.org_x = origin_world.x();
    rh.ray.org_y = origin_world.y();
    rh.ray.org_z = origin_world.z();
    rh.ray.dir_x = d.x();
    rh.ray.dir_y = d.y();
    rh.ray.dir_z = d.z();
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.mask = 0xFFFFFFFFu;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(top_, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
    return rh.ray.tfar;
  }

  void Render(const RenderCamera& camera, ImageRgb8* out) override {
    CommitIfDirty();
    const PinholeIntrinsics& K = camera.K;
    out->Resize(K.width, K.height);
    light_dir_ = shading_.light_dir_world.normalized();
    camera_origin_ = camera.T_world_cam.translation().cast<float>();
    spots_.clear();
    for (const SpotLight& s : shading_.spots) {
      SpotCache c;
      c.position = s.position_world;
      c.axis = s.direction_world.normalized();
      c.cos_outer = std::cos(s.outer_deg * static_cast<float>(M_PI) / 180.0f);
      const float cos_inner = std::cos(s.inner_deg * static_cast<float>(M_PI) / 180.0f);
      c.inv_edge = 1.0f / std::max(cos_inner - c.cos_outer, 1e-4f);
      c.intensity = s.intensity;
      spots_.push_back(c);
    }
    // A pixel at distance d covers d / f metres (facing the camera): the mip footprint.
    metres_per_pixel_per_m_ = static_cast<float>(1.0 / std::max(K.fx, K.fy));
    // Ray through pixel (x, y): R * ((x - cx) / fx, (y - cy) / fy, 1), linear in x and y; with
    // distortion, R * table[x, y] (the undistorted rays, cached per camera model).
    const Eigen::Matrix3f R = camera.T_world_cam.linear().cast<float>();
    R_world_cam_ = R;
    use_ray_table_ = !camera.distortion.IsZero();
    if (use_ray_table_) UpdateRayTable(camera);
    ray_dir_dx_ = R.col(0) * static_cast<float>(1.0 / K.fx);
    ray_dir_dy_ = R.col(1) * static_cast<float>(1.0 / K.fy);
    ray_dir_origin_ =
        R.col(2) - static_cast<float>(K.cx) * ray_dir_dx_ - static_cast<float>(K.cy) * ray_dir_dy_;
    const int tile = options_.tile_px;
    const int tiles_x = (K.width + tile - 1) / tile, tiles_y = (K.height + tile - 1) / tile;
    arena_.execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, tiles_x * tiles_y),
                        [&](const tbb::blocked_range<int>& range) {
                          for (int t = range.begin(); t != range.end(); ++t) {
                            RenderTile(camera, (t % tiles_x) * tile, (t / tiles_x) * tile, out);
                          }
                        });
    });
  }

 private:
  void RenderTile(const RenderCamera& camera, int x0, int y0, ImageRgb8* out) const {
    const PinholeIntrinsics& K = camera.K;
    const Eigen::Vector3f origin = camera.T_world_cam.translation().cast<float>();
    const int x_end = std::min(x0 + options_.tile_px, K.width);
    const int y_end = std::min(y0 + options_.tile_px, K.height);
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    // Primary rays of a 4x4 pixel block are coherent. Embree's default (incoherent) makes
    // rtcIntersect16 about 2x slower here, even on a one-triangle scene.
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) RTCRayHit16 packet;
    alignas(64) int valid[16];
    for (int py = y0; py < y_end; py += kPacket) {
      for (int px = x0; px < x_end; px += kPacket) {
        for (int i = 0; i < 16; ++i) {
          const int x = px + i % kPacket, y = py + i / kPacket;
          valid[i] = (x < x_end && y < y_end) ? -1 : 0;
          // Unnormalised direction R * K^-1 [x, y, 1]: Embree needs no unit vectors, and t then
          // measures depth along the optical axis (z_cam), not distance.
          const Eigen::Vector3f dir_world =
              use_ray_table_
                  ? Eigen::Vector3f(
                        R_world_cam_ *
                        ray_table_[static_cast<size_t>(std::min(y, K.height - 1)) * K.width +
                                   std::min(x, K.width - 1)])
                  : Eigen::Vector3f(ray_dir_origin_ + x * ray_dir_dx_ + y * ray_dir_dy_);
          packet.ray.org_x[i] = origin.x();
          packet.ray.org_y[i] = origin.y();
          packet.ray.org_z[i] = origin.z();
          packet.ray.dir_x[i] = dir_world.x();
          packet.ray.dir_y[i] = dir_world.y();
          packet.ray.dir_z[i] = dir_world.z();
          packet.ray.tnear[i] = 0.0f;
          // tfar is in units of |dir|; max distance is in metres.
          packet.ray.tfar[i] = shading_.max_distance_m / dir_world.norm();
          packet.ray.time[i] = 0.0f;
          packet.ray.mask[i] = 0xFFFFFFFFu;
          packet.ray.id[i] = static_cast<unsigned>(i);
          packet.ray.flags[i] = 0;
          packet.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
          packet.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect16(valid, top_, &context, &packet);
        for (int i = 0; i < 16; ++i) {
          if (!valid[i]) continue;
          const Eigen::Vector3f dir(packet.ray.dir_x[i], packet.ray.dir_y[i], packet.ray.dir_z[i]);
          const float inv_len = 1.0f / dir.norm();
          const Eigen::Vector3f c = Shade(packet, i, dir * inv_len, packet.ray.tfar[i] / inv_len);
          uint8_t* p = out->Pixel(px + i % kPacket, py + i / kPacket);
          for (int k = 0; k < 3; ++k) p[k] = static_cast<uint8_t>(Clamp01(c[k]) * 255.0f + 0.5f);
        }
      }
    }
  }

  void CommitIfDirty() {
    if (dirty_) {
      rtcCommitScene(top_);
      dirty_ = false;
    }
  }

  // Irradiance from the vehicle's lamps at surface point `p` with normal `n` (world frame).
  float LampLight(const Eigen::Vector3f& p, const Eigen::Vector3f& n) const {
    float sum = 0;
    for (const SpotCache& spot : spots_) {
      Eigen::Vector3f l = spot.position - p;
      const float d2 = std::max(l.squaredNorm(), 1e-4f);
      const float inv_d = 1.0f / std::sqrt(d2);
      l *= inv_d;
      const float cos_axis = -l.dot(spot.axis);
      if (cos_axis <= spot.cos_outer) continue;
      const float t = std::min(1.0f, (cos_axis - spot.cos_outer) * spot.inv_edge);
      const float cone = t * t * (3 - 2 * t);  // smooth edge
      sum += spot.intensity * cone * std::max(0.0f, n.dot(l)) * inv_d * inv_d *
             transmission_(d2 * inv_d);  // the lamp's light is attenuated on its way too
    }
    return sum;
  }

  void UpdateRayTable(const RenderCamera& camera) {
    const auto& K = camera.K;
    const auto& d = camera.distortion;
    if (ray_table_.size() == static_cast<size_t>(K.width) * K.height && table_K_.fx == K.fx &&
        table_K_.fy == K.fy && table_K_.cx == K.cx && table_K_.cy == K.cy &&
        table_K_.width == K.width && table_d_.k1 == d.k1 && table_d_.k2 == d.k2 &&
        table_d_.p1 == d.p1 && table_d_.p2 == d.p2 && table_d_.k3 == d.k3) {
      return;
    }
    const CameraModel model{K, d};
    ray_table_.resize(static_cast<size_t>(K.width) * K.height);
    for (int y = 0; y < K.height; ++y) {
      for (int x = 0; x < K.width; ++x) {
        ray_table_[static_cast<size_t>(y) * K.width + x] = model.Unproject({x, y}).cast<float>();
      }
    }
    table_K_ = K;
    table_d_ = d;
  }

  Eigen::Vector3f Background(const Eigen::Vector3f& dir_world) const {
    // Brighter toward the surface, darker toward the depths.
    return shading_.water_rgb * (0.75f + 0.35f * dir_world.z());
  }

  // `dir` is the unit ray direction, `distance_m` the distance to the hit (inf on a miss).
  Eigen::Vector3f Shade(const RTCRayHit16& packet, int i, const Eigen::Vector3f& dir,
                        float distance_m) const {
    const unsigned inst_geom = packet.hit.instID[0][i];
    if (packet.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID || inst_geom >= geom_to_instance_.size()) {
      return Background(dir);
    }
    const Instance& inst = instances_[geom_to_instance_[inst_geom]];
    const Mesh& mesh = *inst.mesh;
    const unsigned prim = packet.hit.primID[i];
    const float u = packet.hit.u[i], v = packet.hit.v[i], w = 1.0f - u - v;
    const Eigen::Vector3i& tri = mesh.triangles[prim];
    const Material& mat = mesh.materials[mesh.material_ids.empty() ? 0 : mesh.material_ids[prim]];

    Eigen::Vector3f albedo = mat.albedo;
    if (mat.textured && inst.mips) {
      const Eigen::Vector2f uv = w * mesh.uvs[tri[0]] + u * mesh.uvs[tri[1]] + v * mesh.uvs[tri[2]];
      // Mip level from the pixel's footprint in texels (isotropic: no slant correction, which
      // keeps grazing views sharp at the cost of a little aliasing).
      const float footprint = distance_m * metres_per_pixel_per_m_ * inst.mips->texels_per_m;
      const int level =
          std::min(FloorLog2(footprint), static_cast<int>(inst.mips->levels.size()) - 1);
      albedo = albedo.cwiseProduct(SampleBilinear(inst.mips->levels[level], uv.x(), uv.y()));
    }
    Eigen::Vector3f color;
    if (mat.emission > 0) {
      color = albedo * mat.emission;
    } else {
      Eigen::Vector3f n_mesh =
          inst.face_normals.empty()
              ? Eigen::Vector3f(w * mesh.normals[tri[0]] + u * mesh.normals[tri[1]] +
                                v * mesh.normals[tri[2]])
              : inst.face_normals[prim];
      Eigen::Vector3f n = inst.R_world_mesh * n_mesh;
      n *= 1.0f / std::sqrt(n.squaredNorm());  // one division, not Eigen's three
      if (n.dot(dir) > 0) n = -n;              // two-sided: winding never matters
      const float lambert = std::max(0.0f, n.dot(light_dir_));
      // A little headlight so that faces turned from the light keep their shape.
      const float head = shading_.headlight * std::max(0.0f, -n.dot(dir));
      float light = shading_.ambient + shading_.diffuse * lambert + head;
      if (!shading_.spots.empty()) light += LampLight(camera_origin_ + dir * distance_m, n);
      color = albedo * light;
    }
    const float transmission = transmission_(distance_m);
    return transmission * color + (1.0f - transmission) * Background(dir);
  }

  RendererOptions options_;
  tbb::task_arena arena_;
  RTCDevice device_ = nullptr;
  RTCScene top_ = nullptr;
  std::vector<Instance> instances_;
  std::vector<int> geom_to_instance_;
  Shading shading_;
  Transmission transmission_;
  Eigen::Vector3f light_dir_ = Eigen::Vector3f::UnitZ();      // normalised, per Render()
  float metres_per_pixel_per_m_ = 0;                          // per Render()
  Eigen::Vector3f ray_dir_origin_, ray_dir_dx_, ray_dir_dy_;  // world ray of pixel (0,0), steps
  Eigen::Matrix3f R_world_cam_ = Eigen::Matrix3f::Identity();
  Eigen::Vector3f camera_origin_ = Eigen::Vector3f::Zero();
  bool use_ray_table_ = false;
  std::vector<Eigen::Vector3f> ray_table_;  // camera-frame rays (z = 1) of a distorted camera
  PinholeIntrinsics table_K_;
  RadTanDistortion table_d_;
  struct SpotCache {
    Eigen::Vector3f position, axis;
    float cos_outer, inv_edge, intensity;
  };
  std::vector<SpotCache> spots_;
  bool dirty_ = true;
};

}  // namespace

std::unique_ptr<Renderer> CreateEmbreeRenderer(const RendererOptions& options) {
  return std::make_unique<EmbreeRenderer>(options);
}

}  // namespace egoexo
