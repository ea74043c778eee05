// Embree 3 backend: one Embree scene per mesh, instanced into a top-level scene so that moving a
// mesh (the ROV) is a transform update, not a BVH rebuild. Rays are traced in 4x4 packets
// (rtcIntersect16: 3-5x faster than rtcIntersect1 here, measured before any code was written).
#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/renderer/renderer.h"
#include "packet_shader.h"
#include "ray_table.h"
#include "texture_sampler.h"

namespace egoexo {

namespace {

constexpr int kPacket = 4;  // 4x4 = 16 rays per rtcIntersect16

using render_internal::BuildMipChain;
using render_internal::FloorLog2;
using render_internal::MipChain;
using render_internal::PacketRays;
using render_internal::PacketScene;
using render_internal::SampleBilinear;
using render_internal::ShadePacket;
using render_internal::Transmission;

inline float Clamp01(float x) { return std::min(1.0f, std::max(0.0f, x)); }

struct Instance {
  std::shared_ptr<const Mesh> mesh;
  std::shared_ptr<const MipChain> mips;        // textured meshes only
  RTCScene scene = nullptr;                    // the mesh's own BVH (movable meshes only)
  unsigned geom_id = RTC_INVALID_GEOMETRY_ID;  // its instance in the top-level scene
  Eigen::Matrix3f R_world_mesh = Eigen::Matrix3f::Identity();  // rotates normals to world
  std::vector<Eigen::Vector3f> face_normals;  // mesh frame, used when the mesh has no normals
  bool visible = true;
  bool movable = false;  // an instance (else: world-space geometry in top)
  bool removed = false;  // a free slot (RemoveMesh)
  // The packet shader takes meshes with vertex normals and one non-emissive material.
  bool packet_shadable = false;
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
    for (auto& inst : instances_) {
      if (inst.scene) rtcReleaseScene(inst.scene);
    }
    rtcReleaseScene(top_);
    rtcReleaseDevice(device_);
  }

  int AddMesh(std::shared_ptr<const Mesh> mesh, const Isometry3& T_world_mesh,
              Motion motion) override {
    EGOEXO_CHECK(mesh != nullptr);
    Instance inst;
    inst.mesh = mesh;
    inst.movable = motion == Motion::kMovable;
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                3 * sizeof(float), mesh->positions.size()));
    // Static meshes go straight into the top-level scene, in world coordinates: one BVH level
    // less to traverse (instancing cost ~25 % of the trace time of the demo's seabed).
    const Eigen::Matrix3f R = T_world_mesh.linear().cast<float>();
    const Eigen::Vector3f t = T_world_mesh.translation().cast<float>();
    for (size_t i = 0; i < mesh->positions.size(); ++i) {
      const Eigen::Vector3f p =
          inst.movable ? mesh->positions[i] : Eigen::Vector3f(R * mesh->positions[i] + t);
      for (int k = 0; k < 3; ++k) vertices[3 * i + k] = p[k];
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
    if (inst.movable) {
      inst.scene = rtcNewScene(device_);
      rtcAttachGeometry(inst.scene, geom);
      rtcCommitScene(inst.scene);
    } else {
      inst.geom_id = rtcAttachGeometry(top_, geom);
      inst.R_world_mesh = R;
      dirty_ = true;
    }
    rtcReleaseGeometry(geom);

    if (mesh->texture && mesh->uvs.size() == mesh->positions.size() && !mesh->triangles.empty()) {
      inst.mips = std::make_shared<const MipChain>(BuildMipChain(*mesh));
    }
    const bool one_material =
        std::all_of(mesh->material_ids.begin(), mesh->material_ids.end(),
                    [&](uint16_t id) { return id == mesh->material_ids.front(); });
    const Material& first = mesh->materials[mesh->material_ids.empty() ? 0 : mesh->material_ids[0]];
    inst.packet_shadable = mesh->normals.size() == mesh->positions.size() && one_material &&
                           first.emission == 0 && (!first.textured || inst.mips);
    if (mesh->normals.size() != mesh->positions.size()) {
      inst.face_normals.reserve(mesh->triangles.size());
      for (const auto& t : mesh->triangles) {
        inst.face_normals.push_back((mesh->positions[t[1]] - mesh->positions[t[0]])
                                        .cross(mesh->positions[t[2]] - mesh->positions[t[0]])
                                        .normalized());
      }
    }
    if (inst.movable) {
      RTCGeometry instance = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_INSTANCE);
      rtcSetGeometryInstancedScene(instance, inst.scene);
      inst.geom_id = rtcAttachGeometry(top_, instance);
      rtcReleaseGeometry(instance);
    }
    int handle = static_cast<int>(instances_.size());
    if (!free_handles_.empty()) {
      handle = free_handles_.back();
      free_handles_.pop_back();
    }
    if (geom_to_instance_.size() <= inst.geom_id) geom_to_instance_.resize(inst.geom_id + 1, -1);
    geom_to_instance_[inst.geom_id] = handle;
    const bool movable = inst.movable;
    if (handle == static_cast<int>(instances_.size())) {
      instances_.push_back(std::move(inst));
    } else {
      instances_[handle] = std::move(inst);
    }
    if (movable) SetMeshPose(handle, T_world_mesh);
    return handle;
  }

  void SetMeshPose(int handle, const Isometry3& T_world_mesh) override {
    EGOEXO_CHECK(handle >= 0 && static_cast<size_t>(handle) < instances_.size());
    Instance& inst = instances_[handle];
    EGOEXO_CHECK(inst.movable && !inst.removed);  // static meshes are baked into the world
    const Eigen::Matrix<float, 3, 4> m = T_world_mesh.matrix().topRows<3>().cast<float>();
    RTCGeometry geom = rtcGetGeometry(top_, inst.geom_id);
    rtcSetGeometryTransform(geom, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, m.data());
    rtcCommitGeometry(geom);
    inst.R_world_mesh = m.leftCols<3>();
    dirty_ = true;
  }

  void RemoveMesh(int handle) override {
    EGOEXO_CHECK(handle >= 0 && static_cast<size_t>(handle) < instances_.size());
    Instance& inst = instances_[handle];
    EGOEXO_CHECK(!inst.removed);
    rtcDetachGeometry(top_, inst.geom_id);
    geom_to_instance_[inst.geom_id] = -1;
    if (inst.scene) rtcReleaseScene(inst.scene);
    // The slot stays (packet scenes are indexed by handle) with an empty mesh until reused.
    static const auto kEmpty = std::make_shared<const Mesh>();
    inst = Instance{};
    inst.mesh = kEmpty;
    inst.removed = true;
    free_handles_.push_back(handle);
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
  std::string device() const override {
    return "Embree " + std::to_string(RTC_VERSION_MAJOR) + "." + std::to_string(RTC_VERSION_MINOR) +
           " ray tracing, " + std::to_string(arena_.max_concurrency()) + " CPU threads";
  }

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
    background_ = nullptr;
    RenderImpl(camera, out, nullptr);
  }

  bool RenderUnless(const RenderCamera& camera, ImageRgb8* out,
                    const std::function<bool()>& cancelled) override {
    background_ = nullptr;
    return RenderImpl(camera, out, &cancelled);
  }

  void RenderOver(const RenderCamera& camera, const ImageRgb8& background, float opacity,
                  ImageRgb8* out) override {
    EGOEXO_CHECK(background.width == camera.K.width && background.height == camera.K.height);
    EGOEXO_CHECK(&background != out);
    background_ = &background;
    opacity_ = std::clamp(opacity, 0.0f, 1.0f);
    RenderImpl(camera, out, nullptr);
    background_ = nullptr;
  }

  // False when `cancelled` said so between tiles (the rest of the tiles are skipped).
  bool RenderImpl(const RenderCamera& camera, ImageRgb8* out,
                  const std::function<bool()>* cancelled) {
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
    packet_scenes_.assign(instances_.size(), PacketScene{});
    for (size_t h = 0; h < instances_.size(); ++h)
      FillPacketScene(instances_[h], &packet_scenes_[h]);
    // Ray through pixel (x, y): R * ((x - cx) / fx, (y - cy) / fy, 1), linear in x and y; with
    // distortion, R * table[x, y] (the undistorted rays, cached per camera model).
    const Eigen::Matrix3f R = camera.T_world_cam.linear().cast<float>();
    R_world_cam_ = R;
    use_ray_table_ = !camera.distortion.IsZero();
    if (use_ray_table_) ray_table_.Update(camera.K, camera.distortion);
    ray_dir_dx_ = R.col(0) * static_cast<float>(1.0 / K.fx);
    ray_dir_dy_ = R.col(1) * static_cast<float>(1.0 / K.fy);
    ray_dir_origin_ =
        R.col(2) - static_cast<float>(K.cx) * ray_dir_dx_ - static_cast<float>(K.cy) * ray_dir_dy_;
    const int tile = options_.tile_px;
    const int tiles_x = (K.width + tile - 1) / tile, tiles_y = (K.height + tile - 1) / tile;
    std::atomic<bool> stop{false};
    arena_.execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, tiles_x * tiles_y),
                        [&](const tbb::blocked_range<int>& range) {
                          for (int t = range.begin(); t != range.end(); ++t) {
                            if (stop.load(std::memory_order_relaxed)) return;
                            if (cancelled && (*cancelled)()) {
                              stop = true;
                              return;
                            }
                            RenderTile(camera, (t % tiles_x) * tile, (t / tiles_x) * tile, out);
                          }
                        });
    });
    return !stop.load();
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
        // Structure-of-arrays loops over the 16 lanes (vectorised by the compiler).
        float xs[16], ys[16];
        for (int i = 0; i < 16; ++i) {
          const int x = px + (i & 3), y = py + (i >> 2);
          valid[i] = (x < x_end && y < y_end) ? -1 : 0;
          xs[i] = static_cast<float>(x);
          ys[i] = static_cast<float>(y);
        }
        if (use_ray_table_) {
          for (int i = 0; i < 16; ++i) {
            const int x = std::min(px + (i & 3), K.width - 1),
                      y = std::min(py + (i >> 2), K.height - 1);
            const size_t at = static_cast<size_t>(y) * K.width + x;
            if (valid[i] && !ray_table_.valid[at]) {
              valid[i] = 0;  // a pixel outside the calibrated field: sees nothing
              PutNoRay(x, y, out);
            }
            const Eigen::Vector3f d = R_world_cam_ * ray_table_.rays[at];
            packet.ray.dir_x[i] = d.x();
            packet.ray.dir_y[i] = d.y();
            packet.ray.dir_z[i] = d.z();
          }
        } else {
          // Unnormalised direction R * K^-1 [x, y, 1]: Embree needs no unit vectors.
          for (int i = 0; i < 16; ++i) {
            packet.ray.dir_x[i] =
                ray_dir_origin_.x() + xs[i] * ray_dir_dx_.x() + ys[i] * ray_dir_dy_.x();
            packet.ray.dir_y[i] =
                ray_dir_origin_.y() + xs[i] * ray_dir_dx_.y() + ys[i] * ray_dir_dy_.y();
            packet.ray.dir_z[i] =
                ray_dir_origin_.z() + xs[i] * ray_dir_dx_.z() + ys[i] * ray_dir_dy_.z();
          }
        }
        for (int i = 0; i < 16; ++i) {
          const float len2 = packet.ray.dir_x[i] * packet.ray.dir_x[i] +
                             packet.ray.dir_y[i] * packet.ray.dir_y[i] +
                             packet.ray.dir_z[i] * packet.ray.dir_z[i];
          packet.ray.org_x[i] = origin.x();
          packet.ray.org_y[i] = origin.y();
          packet.ray.org_z[i] = origin.z();
          packet.ray.tnear[i] = 0.0f;
          // tfar is in units of |dir|; the maximum distance is in metres.
          packet.ray.tfar[i] = shading_.max_distance_m / std::sqrt(len2);
          packet.ray.time[i] = 0.0f;
          packet.ray.mask[i] = 0xFFFFFFFFu;
          packet.ray.id[i] = static_cast<unsigned>(i);
          packet.ray.flags[i] = 0;
          packet.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
          packet.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect16(valid, top_, &context, &packet);
        ShadeHits(packet, valid, px, py, out);
      }
    }
  }

  // Shades the valid lanes of a traced packet into `out`: the lanes that hit the packet's most
  // common packet-shadable mesh together (packet_shader.h), the others one by one.
  void ShadeHits(const RTCRayHit16& packet, const int* valid, int px, int py,
                 ImageRgb8* out) const {
    PacketRays rays;
    int handle_of[16];
    int counts_best = 0, best = -1;
    for (int i = 0; i < 16; ++i) {
      const float dx = packet.ray.dir_x[i], dy = packet.ray.dir_y[i], dz = packet.ray.dir_z[i];
      const float inv_len = 1.0f / std::sqrt(dx * dx + dy * dy + dz * dz);
      rays.dir[0][i] = dx * inv_len;
      rays.dir[1][i] = dy * inv_len;
      rays.dir[2][i] = dz * inv_len;
      rays.distance_m[i] = packet.ray.tfar[i] / inv_len;
      const unsigned g = TopLevelId(packet, i);
      handle_of[i] = (valid[i] && packet.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID &&
                      g < geom_to_instance_.size())
                         ? geom_to_instance_[g]
                         : -1;
    }
    // The mesh most lanes hit (usually all 16 hit the seabed).
    for (int i = 0; i < 16; ++i) {
      const int h = handle_of[i];
      if (h < 0 || h == best || !instances_[h].packet_shadable) continue;
      int n = 0;
      for (int j = 0; j < 16; ++j) n += handle_of[j] == h;
      if (n > counts_best) counts_best = n, best = h;
    }
    bool done[16] = {};
    // The packet shader carries at most kMaxPacketSpots lamps; more go the scalar way.
    if (options_.packet_shading && best >= 0 && counts_best >= 4 &&
        spots_.size() <= static_cast<size_t>(render_internal::kMaxPacketSpots)) {
      int first = 0;
      while (handle_of[first] != best) ++first;
      for (int i = 0; i < 16; ++i) {
        // Lanes of other meshes borrow a valid lane's hit (their result is discarded).
        const int src = handle_of[i] == best ? i : first;
        rays.u[i] = packet.hit.u[src];
        rays.v[i] = packet.hit.v[src];
        rays.prim[i] = static_cast<int>(packet.hit.primID[src]);
        if (src != i) rays.distance_m[i] = rays.distance_m[first];
      }
      float rgb[3][16];
      ShadePacket(packet_scenes_[best], rays, rgb);
      for (int i = 0; i < 16; ++i) {
        if (handle_of[i] != best) continue;
        Put(px + i % kPacket, py + i / kPacket, rgb[0][i], rgb[1][i], rgb[2][i], true, out);
        done[i] = true;
      }
    }
    for (int i = 0; i < 16; ++i) {
      if (!valid[i] || done[i]) continue;
      const float d = packet.ray.tfar[i];
      const Eigen::Vector3f dir(packet.ray.dir_x[i], packet.ray.dir_y[i], packet.ray.dir_z[i]);
      const float inv_len = 1.0f / dir.norm();
      const Eigen::Vector3f c = Shade(packet, i, dir * inv_len, d / inv_len);
      Put(px + i % kPacket, py + i / kPacket, c[0], c[1], c[2], handle_of[i] >= 0, out);
    }
  }

  // A pixel with no ray (outside a distorted camera's field): the background image, or the water
  // along the optical axis.
  void PutNoRay(int x, int y, ImageRgb8* out) const {
    if (background_) {
      std::memcpy(out->Pixel(x, y), background_->Pixel(x, y), 3);
      return;
    }
    const Eigen::Vector3f c = Background(R_world_cam_.col(2));
    Put(x, y, c[0], c[1], c[2], false, out);
  }

  // Writes a shaded pixel, or, over a background, blends hits into it and keeps it for misses.
  void Put(int x, int y, float r, float g, float b, bool hit, ImageRgb8* out) const {
    uint8_t* p = out->Pixel(x, y);
    const float c[3] = {r, g, b};
    if (background_) {
      const uint8_t* q = background_->Pixel(x, y);
      for (int k = 0; k < 3; ++k) {
        p[k] = hit ? static_cast<uint8_t>(opacity_ * Clamp01(c[k]) * 255.0f +
                                          (1.0f - opacity_) * q[k] + 0.5f)
                   : q[k];
      }
      return;
    }
    for (int k = 0; k < 3; ++k) p[k] = static_cast<uint8_t>(Clamp01(c[k]) * 255.0f + 0.5f);
  }

  void FillPacketScene(const Instance& inst, PacketScene* s) const {
    const Mesh& mesh = *inst.mesh;
    s->triangles = reinterpret_cast<const int*>(mesh.triangles.data());
    s->normals =
        mesh.normals.empty() ? nullptr : reinterpret_cast<const float*>(mesh.normals.data());
    s->uvs = mesh.uvs.empty() ? nullptr : reinterpret_cast<const float*>(mesh.uvs.data());
    const Material& mat = mesh.materials[mesh.material_ids.empty() ? 0 : mesh.material_ids[0]];
    s->mips = mat.textured ? inst.mips.get() : nullptr;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) s->R_world_mesh[3 * r + c] = inst.R_world_mesh(r, c);
      s->albedo[r] = mat.albedo[r];
      s->light_dir[r] = light_dir_[r];
      s->water[r] = shading_.water_rgb[r];
      s->camera_origin[r] = camera_origin_[r];
    }
    s->ambient = shading_.ambient;
    s->diffuse = shading_.diffuse;
    s->headlight = shading_.headlight;
    s->num_spots = std::min<int>(static_cast<int>(spots_.size()), render_internal::kMaxPacketSpots);
    for (int l = 0; l < s->num_spots; ++l) {
      for (int k = 0; k < 3; ++k) {
        s->spot_pos[l][k] = spots_[l].position[k];
        s->spot_axis[l][k] = spots_[l].axis[k];
      }
      s->spot_cos_outer[l] = spots_[l].cos_outer;
      s->spot_inv_edge[l] = spots_[l].inv_edge;
      s->spot_intensity[l] = spots_[l].intensity;
    }
    s->beta_per_m = shading_.beta_per_m;
    s->max_distance_m = transmission_.max_m();
    s->metres_per_pixel_per_m = metres_per_pixel_per_m_;
  }

  // The id in the top-level scene of what lane i hit: its instance, or a static geometry.
  static unsigned TopLevelId(const RTCRayHit16& packet, int i) {
    const unsigned inst = packet.hit.instID[0][i];
    return inst != RTC_INVALID_GEOMETRY_ID ? inst : packet.hit.geomID[i];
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

  Eigen::Vector3f Background(const Eigen::Vector3f& dir_world) const {
    // Brighter toward the surface, darker toward the depths.
    return shading_.water_rgb * (0.75f + 0.35f * dir_world.z());
  }

  // `dir` is the unit ray direction, `distance_m` the distance to the hit (inf on a miss).
  Eigen::Vector3f Shade(const RTCRayHit16& packet, int i, const Eigen::Vector3f& dir,
                        float distance_m) const {
    const unsigned inst_geom = TopLevelId(packet, i);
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
      albedo = albedo.cwiseProduct(SampleBilinear(*inst.mips, level, uv.x(), uv.y()));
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
  std::vector<int> free_handles_;  // removed slots, reused by AddMesh
  Shading shading_;
  Transmission transmission_;
  Eigen::Vector3f light_dir_ = Eigen::Vector3f::UnitZ();      // normalised, per Render()
  float metres_per_pixel_per_m_ = 0;                          // per Render()
  Eigen::Vector3f ray_dir_origin_, ray_dir_dx_, ray_dir_dy_;  // world ray of pixel (0,0), steps
  Eigen::Matrix3f R_world_cam_ = Eigen::Matrix3f::Identity();
  Eigen::Vector3f camera_origin_ = Eigen::Vector3f::Zero();
  bool use_ray_table_ = false;
  render_internal::RayTable ray_table_;  // the rays of a distorted camera
  struct SpotCache {
    Eigen::Vector3f position, axis;
    float cos_outer, inv_edge, intensity;
  };
  std::vector<SpotCache> spots_;
  std::vector<PacketScene> packet_scenes_;  // per instance, per Render()
  const ImageRgb8* background_ = nullptr;   // RenderOver's, during the call
  float opacity_ = 1.0f;
  bool dirty_ = true;
};

}  // namespace

std::unique_ptr<Renderer> CreateEmbreeRenderer(const RendererOptions& options) {
  return std::make_unique<EmbreeRenderer>(options);
}

}  // namespace egoexo
