// Embree 3 backend. Static meshes are baked in world coordinates into one scene (`world_`);
// each movable mesh has a scene of its own, instanced into a second scene (`objects_`), so that
// moving one (the ROV) is a transform update, not a BVH rebuild. Rays are traced in 4x4 packets
// (rtcIntersect16: 3-5x faster than rtcIntersect1 here, measured before any code was written):
// every packet against the world, and against the objects only where their boxes project: the
// ROV covers a small part of an orbit view, and tracing every packet through its instance cost
// 1.7 ms of a 14 ms frame (docs/BENCHMARKS.md).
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
#include "primary_packet.h"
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
using render_internal::PixelRect;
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
  Isometry3 T_world_mesh = Isometry3::Identity();
  Eigen::Vector3f box_min_mesh = Eigen::Vector3f::Zero(), box_max_mesh = Eigen::Vector3f::Zero();
  std::vector<Eigen::Vector3f> face_normals;  // mesh frame, used when the mesh has no normals
  bool visible = true;
  bool movable = false;  // an instance in objects_ (else: world-space geometry in world_)
  bool removed = false;  // a free slot (RemoveMesh)
  // The packet shader takes meshes with vertex normals and one non-emissive material.
  bool packet_shadable = false;
  std::vector<render_internal::TriangleRecord> triangles;  // packet-shadable meshes only
  std::vector<float> materials;  // PacketScene::materials (packet-shadable meshes only)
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
    // The world is built once (static meshes are placed once: one BVH over all their
    // triangles, 2-3 % faster to trace than a dynamic scene's BVH per mesh); the objects change
    // at run time (ground tiles come and go, the ROV moves): a dynamic scene, which rebuilds only
    // what changed.
    world_ = rtcNewScene(device_);
    objects_ = rtcNewScene(device_);
    rtcSetSceneFlags(objects_, RTC_SCENE_FLAG_DYNAMIC);
    rtcSetSceneBuildQuality(objects_, RTC_BUILD_QUALITY_LOW);
    transmission_.Set(shading_.beta_per_m);
  }

  ~EmbreeRenderer() override {
    for (auto& inst : instances_) {
      if (inst.scene) rtcReleaseScene(inst.scene);
    }
    rtcReleaseScene(objects_);
    rtcReleaseScene(world_);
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
    // Static meshes go straight into the world scene, in world coordinates: one BVH level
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
      inst.geom_id = rtcAttachGeometry(world_, geom);
      inst.R_world_mesh = R;
      inst.T_world_mesh = T_world_mesh;
      dirty_ = true;
    }
    inst.box_min_mesh = inst.box_max_mesh = Eigen::Vector3f::Zero();
    if (!mesh->positions.empty()) {
      inst.box_min_mesh = inst.box_max_mesh = mesh->positions[0];
      for (const Eigen::Vector3f& p : mesh->positions) {
        inst.box_min_mesh = inst.box_min_mesh.cwiseMin(p);
        inst.box_max_mesh = inst.box_max_mesh.cwiseMax(p);
      }
    }
    rtcReleaseGeometry(geom);

    if (mesh->texture && mesh->uvs.size() == mesh->positions.size() && !mesh->triangles.empty()) {
      inst.mips = std::make_shared<const MipChain>(BuildMipChain(*mesh));
    }
    // The packet shader takes meshes with vertex normals whose materials are all plain, or
    // which have one textured material (with its mip levels).
    const bool one_material =
        std::all_of(mesh->material_ids.begin(), mesh->material_ids.end(),
                    [&](uint16_t id) { return id == mesh->material_ids.front(); });
    const bool textured = std::any_of(mesh->materials.begin(), mesh->materials.end(),
                                      [](const Material& m) { return m.textured; });
    inst.packet_shadable = mesh->normals.size() == mesh->positions.size() &&
                           (!textured || (one_material && inst.mips));
    if (inst.packet_shadable) {
      inst.triangles = render_internal::BuildTriangleRecords(*mesh);
      for (const Material& m : mesh->materials) {
        inst.materials.insert(inst.materials.end(),
                              {m.albedo.x(), m.albedo.y(), m.albedo.z(), m.emission});
      }
    }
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
      inst.geom_id = rtcAttachGeometry(objects_, instance);
      rtcReleaseGeometry(instance);
    }
    std::vector<int>& geom_to_instance = GeomToInstance(inst.movable);
    int handle = static_cast<int>(instances_.size());
    if (!free_handles_.empty()) {
      handle = free_handles_.back();
      free_handles_.pop_back();
    }
    if (geom_to_instance.size() <= inst.geom_id) geom_to_instance.resize(inst.geom_id + 1, -1);
    geom_to_instance[inst.geom_id] = handle;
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
    RTCGeometry geom = rtcGetGeometry(objects_, inst.geom_id);
    rtcSetGeometryTransform(geom, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, m.data());
    rtcCommitGeometry(geom);
    inst.R_world_mesh = m.leftCols<3>();
    inst.T_world_mesh = T_world_mesh;
    dirty_ = true;
  }

  void RemoveMesh(int handle) override {
    EGOEXO_CHECK(handle >= 0 && static_cast<size_t>(handle) < instances_.size());
    Instance& inst = instances_[handle];
    EGOEXO_CHECK(!inst.removed);
    rtcDetachGeometry(SceneOf(inst), inst.geom_id);
    GeomToInstance(inst.movable)[inst.geom_id] = -1;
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
    RTCGeometry geom = rtcGetGeometry(SceneOf(inst), inst.geom_id);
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
    // The world, then the objects up to the world's hit (tfar is its distance then).
    rtcIntersect1(world_, &context, &rh);
    rtcIntersect1(objects_, &context, &rh);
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
    R_world_cam_ = camera.T_world_cam.linear().cast<float>();
    use_ray_table_ = !camera.distortion.IsZero();
    if (use_ray_table_) ray_table_.Update(camera.K, camera.distortion);
    pinhole_ = render_internal::MakePinholeRays(camera.T_world_cam, K, shading_.max_distance_m);
    FindObjectRects(camera);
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
  // Where the visible movable meshes can be on screen this render (object_rects_), and whether
  // there is any static geometry to trace (world_visible_). A distorted camera's rays are not
  // the pinhole's: its objects are looked for everywhere.
  void FindObjectRects(const RenderCamera& camera) {
    const PinholeIntrinsics& K = camera.K;
    object_rects_.clear();
    world_visible_ = false;
    for (const Instance& inst : instances_) {
      if (inst.removed || !inst.visible) continue;
      if (!inst.movable) {
        world_visible_ = true;
        continue;
      }
      const PixelRect r = use_ray_table_ ? PixelRect{0, 0, K.width, K.height}
                                         : render_internal::ScreenRectOfBox(
                                               inst.box_min_mesh, inst.box_max_mesh,
                                               inst.T_world_mesh, camera.T_world_cam, K);
      if (r.x0 < r.x1 && r.y0 < r.y1) object_rects_.push_back(r);
    }
    // Many objects (ground tiles): one rectangle around them all, tested per packet at no cost.
    constexpr size_t kMaxRects = 16;
    if (object_rects_.size() > kMaxRects) {
      PixelRect all = object_rects_[0];
      for (const PixelRect& r : object_rects_) {
        all.x0 = std::min(all.x0, r.x0), all.y0 = std::min(all.y0, r.y0);
        all.x1 = std::max(all.x1, r.x1), all.y1 = std::max(all.y1, r.y1);
      }
      object_rects_.assign(1, all);
    }
  }

  void RenderTile(const RenderCamera& camera, int x0, int y0, ImageRgb8* out) const {
    const PinholeIntrinsics& K = camera.K;
    const int x_end = std::min(x0 + options_.tile_px, K.width);
    const int y_end = std::min(y0 + options_.tile_px, K.height);
    // The objects that may be seen in this tile.
    PixelRect rects[16];
    int num_rects = 0;
    for (const PixelRect& r : object_rects_) {
      if (r.Overlaps(x0, y0, x_end - x0, y_end - y0)) rects[num_rects++] = r;
    }
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    // Primary rays of a 4x4 pixel block are coherent. Embree's default (incoherent) makes
    // rtcIntersect16 about 2x slower here, even on a one-triangle scene.
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    // The world is traced a chunk of packets at a time (a ray stream, rtcIntersectNM): Embree
    // traverses a coherent stream's packets together, which cut the demo scene's tracing from
    // 7.0 to 6.4 ms per 640x480 frame here, under BM_TraceOnly's one packet at a time (6.6).
    constexpr int kChunk = 16;  // a 16x16-pixel tile
    alignas(64) RTCRayHit16 packets[kChunk];
    alignas(64) int valid[kChunk][16];
    int chunk_x[kChunk], chunk_y[kChunk], n = 0;
    auto flush = [&] {
      if (world_visible_) {
        rtcIntersectNM(world_, &context, reinterpret_cast<RTCRayHitN*>(packets), 16, n,
                       sizeof(RTCRayHit16));
      }
      // The objects after the world: tfar is now the world's hit, so only nearer objects hit.
      // Where they may be in every packet (the fused ground's tiles are objects), as a stream too.
      bool objects[kChunk], all = num_rects > 0;
      for (int p = 0; p < n; ++p) {
        objects[p] = false;
        for (int r = 0; r < num_rects && !objects[p]; ++r)
          objects[p] = rects[r].Overlaps(chunk_x[p], chunk_y[p], kPacket, kPacket);
        all &= objects[p];
      }
      if (all) {
        rtcIntersectNM(objects_, &context, reinterpret_cast<RTCRayHitN*>(packets), 16, n,
                       sizeof(RTCRayHit16));
      }
      for (int p = 0; p < n; ++p) {
        if (objects[p] && !all) rtcIntersect16(valid[p], objects_, &context, &packets[p]);
        ShadeHits(packets[p], valid[p], chunk_x[p], chunk_y[p], out);
      }
      n = 0;
    };
    for (int py = y0; py < y_end; py += kPacket) {
      for (int px = x0; px < x_end; px += kPacket) {
        render_internal::MakePinholePacket(pinhole_, px, py, x_end, y_end, &packets[n], valid[n]);
        if (use_ray_table_) TableRays(K, px, py, &packets[n], valid[n], out);
        // A stream takes no valid mask: a lane without a ray is inactive (tfar < tnear). (Set
        // here, not as a select in MakePinholePacket: that made the whole trace 20 % slower.)
        for (int i = 0; i < 16; ++i) {
          if (!valid[n][i]) packets[n].ray.tfar[i] = -std::numeric_limits<float>::infinity();
        }
        chunk_x[n] = px, chunk_y[n] = py;
        if (++n == kChunk) flush();
      }
    }
    if (n > 0) flush();
  }

  // A distorted camera's rays from the table (MakePinholePacket set the rest of the packet).
  void TableRays(const PinholeIntrinsics& K, int px, int py, RTCRayHit16* packet, int* valid,
                 ImageRgb8* out) const {
    for (int i = 0; i < 16; ++i) {
      const int x = std::min(px + (i & 3), K.width - 1), y = std::min(py + (i >> 2), K.height - 1);
      const size_t at = static_cast<size_t>(y) * K.width + x;
      if (valid[i] && !ray_table_.valid[at]) {
        valid[i] = 0;  // a pixel outside the calibrated field: sees nothing
        PutNoRay(x, y, out);
      }
      const Eigen::Vector3f d = R_world_cam_ * ray_table_.rays[at];
      packet->ray.dir_x[i] = d.x();
      packet->ray.dir_y[i] = d.y();
      packet->ray.dir_z[i] = d.z();
      packet->ray.tfar[i] = shading_.max_distance_m / d.norm();  // in units of |dir|
    }
  }

  // Shades the valid lanes of a traced packet into `out`: the lanes that hit the packet's most
  // common packet-shadable mesh together (packet_shader.h), the others one by one.
  void ShadeHits(const RTCRayHit16& packet, const int* valid, int px, int py,
                 ImageRgb8* out) const {
    PacketRays rays;
    render_internal::PacketHitsToRays(packet, &rays);
    int handle_of[16];
    // The mesh most lanes hit: usually all 16 hit the same (the seabed, a tile), found at once.
    int counts_best = 0, best = -1;
    bool same = true;
    for (int i = 0; i < 16; ++i) {
      same &= (valid[i] != 0) & (packet.hit.geomID[i] == packet.hit.geomID[0]) &
              (packet.hit.instID[0][i] == packet.hit.instID[0][0]);
    }
    if (same) {
      const int h = HandleOf(packet, 0);
      for (int i = 0; i < 16; ++i) handle_of[i] = h;
      if (h >= 0 && instances_[h].packet_shadable) best = h, counts_best = 16;
    } else {
      for (int i = 0; i < 16; ++i) handle_of[i] = valid[i] ? HandleOf(packet, i) : -1;
    }
    for (int i = 0; i < 16 && !same && counts_best < 16 - i; ++i) {
      const int h = handle_of[i];
      if (h < 0 || h == best || !instances_[h].packet_shadable) continue;
      int n = 0;
      for (int j = i; j < 16; ++j) n += handle_of[j] == h;
      if (n > counts_best) counts_best = n, best = h;
    }
    float rgb[3][16];
    bool write[16], hit[16], any_water = false;
    for (int i = 0; i < 16; ++i) {
      write[i] = valid[i] != 0;
      hit[i] = handle_of[i] >= 0;
      any_water |= write[i] & !hit[i];
    }
    bool done[16] = {};
    // The packet shader carries at most kMaxPacketSpots lamps; more go the scalar way.
    if (options_.packet_shading && best >= 0 && counts_best >= 4 &&
        spots_.size() <= static_cast<size_t>(render_internal::kMaxPacketSpots)) {
      if (counts_best < 16) {
        int first = 0;
        while (handle_of[first] != best) ++first;
        for (int i = 0; i < 16; ++i) {
          if (handle_of[i] == best) continue;
          // Lanes of other meshes borrow a valid lane's hit (their result is discarded).
          rays.u[i] = rays.u[first];
          rays.v[i] = rays.v[first];
          rays.prim[i] = rays.prim[first];
          rays.distance_m[i] = rays.distance_m[first];
        }
      }
      ShadePacket(packet_scenes_[best], rays, rgb);
      for (int i = 0; i < 16; ++i) done[i] = handle_of[i] == best;
    }
    for (int i = 0; i < 16; ++i) {
      if (!hit[i] || done[i]) continue;
      const Eigen::Vector3f dir(packet.ray.dir_x[i], packet.ray.dir_y[i], packet.ray.dir_z[i]);
      const float inv_len = 1.0f / dir.norm();
      const Eigen::Vector3f c = Shade(packet, i, dir * inv_len, packet.ray.tfar[i] / inv_len);
      for (int k = 0; k < 3; ++k) rgb[k][i] = c[k];
    }
    if (any_water) render_internal::FillWater(shading_.water_rgb.data(), rays, hit, rgb);
    if (background_) {
      render_internal::BlendPacket(rgb, write, hit, *background_, opacity_, px, py, out);
    } else {
      render_internal::StorePacket(rgb, write, px, py, out);
    }
  }

  // A pixel with no ray (outside a distorted camera's field): the background image, or the water
  // along the optical axis.
  void PutNoRay(int x, int y, ImageRgb8* out) const {
    uint8_t* p = out->Pixel(x, y);
    if (background_) {
      std::memcpy(p, background_->Pixel(x, y), 3);
      return;
    }
    const Eigen::Vector3f c = Background(R_world_cam_.col(2));
    for (int k = 0; k < 3; ++k) p[k] = static_cast<uint8_t>(Clamp01(c[k]) * 255.0f + 0.5f);
  }

  void FillPacketScene(const Instance& inst, PacketScene* s) const {
    const Mesh& mesh = *inst.mesh;
    s->triangles = inst.triangles.data();
    s->materials = inst.materials.data();
    const Material& mat = mesh.materials[mesh.material_ids.empty() ? 0 : mesh.material_ids[0]];
    s->mips = mat.textured ? inst.mips.get() : nullptr;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) s->R_world_mesh[3 * r + c] = inst.R_world_mesh(r, c);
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

  // The instance lane i hit (-1: none): an object (its instance in objects_) or world geometry.
  int HandleOf(const RTCRayHit16& packet, int i) const {
    if (packet.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) return -1;
    const unsigned object = packet.hit.instID[0][i];
    const bool movable = object != RTC_INVALID_GEOMETRY_ID;
    const std::vector<int>& map = movable ? object_geom_to_instance_ : world_geom_to_instance_;
    const unsigned id = movable ? object : packet.hit.geomID[i];
    return id < map.size() ? map[id] : -1;
  }

  RTCScene SceneOf(const Instance& inst) const { return inst.movable ? objects_ : world_; }
  std::vector<int>& GeomToInstance(bool movable) {
    return movable ? object_geom_to_instance_ : world_geom_to_instance_;
  }

  void CommitIfDirty() {
    if (dirty_) {
      rtcCommitScene(world_);
      rtcCommitScene(objects_);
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
    return shading_.water_rgb * render_internal::WaterBrightness(dir_world.z());
  }

  // `dir` is the unit ray direction, `distance_m` the distance to the hit (inf on a miss).
  Eigen::Vector3f Shade(const RTCRayHit16& packet, int i, const Eigen::Vector3f& dir,
                        float distance_m) const {
    const int handle = HandleOf(packet, i);
    if (handle < 0) return Background(dir);
    const Instance& inst = instances_[handle];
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
  RTCScene world_ = nullptr;    // static meshes, in world coordinates
  RTCScene objects_ = nullptr;  // movable meshes, instanced
  std::vector<Instance> instances_;
  std::vector<int> world_geom_to_instance_, object_geom_to_instance_;  // Embree id -> handle
  std::vector<int> free_handles_;  // removed slots, reused by AddMesh
  Shading shading_;
  Transmission transmission_;
  Eigen::Vector3f light_dir_ = Eigen::Vector3f::UnitZ();  // normalised, per Render()
  float metres_per_pixel_per_m_ = 0;                      // per Render()
  render_internal::PinholeRays pinhole_;                  // per Render()
  std::vector<PixelRect> object_rects_;                   // where objects may be seen, per Render()
  bool world_visible_ = false;                            // any static mesh to trace, per Render()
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
