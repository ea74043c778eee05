// Render + JPEG encode per frame from an orbit camera behind the ROV, at 640x480 and 1280x720,
// with 1 and 2 render threads, of two scenes (the `scene` argument):
//   0: the demo's synthetic seabed (142k triangles, one 2048² texture), guideline and ROV;
//   1: what the server draws in a dive: the ground fused from the demo dive's keyframes (its
//      tiles, each an instance as the server adds them), the trajectory tube and the ROV.
//   build/bin/bench_render --benchmark_min_time=2
#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>

#include <algorithm>
#include <limits>
#include <vector>

#include "demo_dive.h"
#include "demo_scene.h"
#include "egoexo/common/mesh.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/renderer/renderer.h"
#include "egoexo/sim/path.h"
#include "egoexo/sim/seabed.h"

namespace egoexo {
namespace {

// The ground fused from the demo dive's keyframes (true poses and points) and the ROV's path.
struct FusedDive {
  std::shared_ptr<const ground::GroundSnapshot> ground;
  std::vector<Eigen::Vector3f> path_world;  // the ROV's, every frame
  Isometry3 T_world_body;                   // the last frame's
};

const FusedDive& DemoFusedDive() {
  static const FusedDive fused = [] {
    const Dive& d = MakeDive();
    ground::GroundFusion fusion(ground::GroundOptions{}, ground::ProjectorOf(d.camera),
                                ground::ImageSizeOf(d.camera));
    for (const auto& in : d.keyframes) fusion.Process(in);
    FusedDive f;
    f.ground = fusion.Snapshot();
    for (const Isometry3& T : d.T_world_body) f.path_world.push_back(T.translation().cast<float>());
    f.T_world_body = d.T_world_body.back();
    return f;
  }();
  return fused;
}

// The meshes of scene 0 or 1 without the ROV and the path, and their poses: what BM_TraceOnly
// traces.
std::vector<std::pair<std::shared_ptr<const Mesh>, Isometry3>> Surfaces(int scene) {
  if (scene == 0) return {{DemoSeabed().mesh(), Isometry3::Identity()}};
  std::vector<std::pair<std::shared_ptr<const Mesh>, Isometry3>> tiles;
  const FusedDive& f = DemoFusedDive();
  for (const auto& [key, tile] : f.ground->tiles)
    tiles.push_back({tile.mesh, f.ground->T_world_ground});
  return tiles;
}

struct Scene {
  std::unique_ptr<Renderer> renderer;
  RenderCamera camera;
};

Scene MakeScene(int threads, int width, int height, int scene) {
  Scene s;
  RendererOptions options;
  options.num_threads = threads;
  s.renderer = CreateEmbreeRenderer(options);
  if (scene == 0) {
    s.camera = AddDemoScene(s.renderer.get(), width, height).camera;
    return s;
  }
  // As the server's RenderService adds them: tiles and the path as instances (they change
  // during a dive), the path self-lit.
  const FusedDive& f = DemoFusedDive();
  for (const auto& [mesh, T_world_mesh] : Surfaces(1))
    s.renderer->AddMesh(mesh, T_world_mesh, Renderer::Motion::kMovable);
  Material line;
  line.albedo = {1.0f, 0.55f, 0.1f};
  line.emission = 0.9f;
  s.renderer->AddMesh(std::make_shared<const Mesh>(MakeTube(f.path_world, 0.015f, 6, line)),
                      Isometry3::Identity(), Renderer::Motion::kMovable);
  s.renderer->AddMesh(MakeProceduralRov().mesh, f.T_world_body, Renderer::Motion::kMovable);
  s.camera = OrbitBenchCamera(f.T_world_body.translation(), width, height);
  return s;
}

void BM_Render(benchmark::State& state) {
  Scene s = MakeScene(state.range(2), state.range(0), state.range(1), state.range(3));
  ImageRgb8 image;
  for (auto _ : state) s.renderer->Render(s.camera, &image);
  state.counters["Mrays/s"] = benchmark::Counter(
      static_cast<double>(state.range(0) * state.range(1)) * state.iterations() / 1e6,
      benchmark::Counter::kIsRate);
}

void BM_RenderEncode(benchmark::State& state) {
  Scene s = MakeScene(state.range(2), state.range(0), state.range(1), state.range(3));
  ImageRgb8 image;
  JpegCodec jpeg;
  std::vector<uint8_t> bytes;
  for (auto _ : state) {
    s.renderer->Render(s.camera, &image);
    bytes.clear();
    jpeg.Encode(image, 80, &bytes);
  }
  state.counters["KB"] = static_cast<double>(bytes.size()) / 1024.0;
}

void BM_Encode(benchmark::State& state) {
  Scene s = MakeScene(1, state.range(0), state.range(1), 0);
  ImageRgb8 image;
  s.renderer->Render(s.camera, &image);
  JpegCodec jpeg;
  std::vector<uint8_t> bytes;
  for (auto _ : state) {
    bytes.clear();
    jpeg.Encode(image, 80, &bytes);
  }
}

// The floor under BM_Render: the same primary rays against the same seabed in plain Embree
// (one level, no instancing, no shading, one thread), so that BM_Render / BM_TraceOnly is the
// overhead of our renderer, measured in the same process. BM_TraceStream traces the same rays a
// 16x16 tile at a time as a stream of packets (rtcIntersectNM), as the renderer does.
// The scene's surfaces in one static Embree scene, in world coordinates (one BVH over all their
// triangles).
struct PlainScene {
  RTCDevice device = rtcNewDevice(nullptr);
  RTCScene scene = rtcNewScene(device);
  explicit PlainScene(int which) {
    for (const auto& [mesh, T_world_mesh] : Surfaces(which)) {
      RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
          geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, mesh->positions.size()));
      for (size_t i = 0; i < mesh->positions.size(); ++i) {
        const Eigen::Vector3f p = (T_world_mesh * mesh->positions[i].cast<double>()).cast<float>();
        for (int k = 0; k < 3; ++k) v[3 * i + k] = p[k];
      }
      auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
          geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, mesh->triangles.size()));
      for (size_t i = 0; i < mesh->triangles.size(); ++i) {
        for (int k = 0; k < 3; ++k) idx[3 * i + k] = static_cast<unsigned>(mesh->triangles[i][k]);
      }
      rtcCommitGeometry(geom);
      rtcAttachGeometry(scene, geom);
      rtcReleaseGeometry(geom);
    }
    rtcCommitScene(scene);
  }
  ~PlainScene() {
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
  }
};

// The primary rays of the 4x4 pixels at (px, py), unnormalised, to infinity.
void PrimaryPacket(const RenderCamera& camera, int px, int py, RTCRayHit16* r) {
  const Eigen::Matrix3f R = camera.T_world_cam.linear().cast<float>();
  const Eigen::Vector3f o = camera.T_world_cam.translation().cast<float>();
  for (int i = 0; i < 16; ++i) {
    const Eigen::Vector3f d = R * camera.K.Unproject({px + i % 4, py + i / 4}).cast<float>();
    r->ray.org_x[i] = o.x(), r->ray.org_y[i] = o.y(), r->ray.org_z[i] = o.z();
    r->ray.dir_x[i] = d.x(), r->ray.dir_y[i] = d.y(), r->ray.dir_z[i] = d.z();
    r->ray.tnear[i] = 0, r->ray.tfar[i] = std::numeric_limits<float>::infinity();
    r->ray.time[i] = 0, r->ray.mask[i] = ~0u, r->ray.flags[i] = 0, r->ray.id[i] = i;
    r->hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
  }
}

// What both trace benchmarks set up: the camera (of the renderer's scene), the plain scene and a
// coherent context.
struct TraceSetUp {
  explicit TraceSetUp(const benchmark::State& state)
      : width(state.range(0)),
        height(state.range(1)),
        camera(MakeScene(1, width, height, state.range(2)).camera),
        plain(state.range(2)) {
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  }
  const int width, height;
  const RenderCamera camera;
  const PlainScene plain;
  RTCIntersectContext context;
};

void BM_TraceOnly(benchmark::State& state) {
  TraceSetUp t(state);
  const int width = t.width, height = t.height;
  int64_t hits = 0;
  for (auto _ : state) {
    for (int py = 0; py < height; py += 4) {
      for (int px = 0; px < width; px += 4) {
        alignas(64) RTCRayHit16 r;
        alignas(64) int valid[16];
        std::fill(valid, valid + 16, -1);
        PrimaryPacket(t.camera, px, py, &r);
        rtcIntersect16(valid, t.plain.scene, &t.context, &r);
        hits += r.hit.geomID[0] != RTC_INVALID_GEOMETRY_ID;
      }
    }
  }
  benchmark::DoNotOptimize(hits);
}

void BM_TraceStream(benchmark::State& state) {
  TraceSetUp t(state);
  const int width = t.width, height = t.height;
  int64_t hits = 0;
  constexpr int kTile = 16, kPackets = (kTile / 4) * (kTile / 4);
  std::vector<RTCRayHit16> packets(kPackets);
  for (auto _ : state) {
    for (int ty = 0; ty < height; ty += kTile) {
      for (int tx = 0; tx < width; tx += kTile) {
        for (int p = 0; p < kPackets; ++p)
          PrimaryPacket(t.camera, tx + 4 * (p % 4), ty + 4 * (p / 4), &packets[p]);
        rtcIntersectNM(t.plain.scene, &t.context, reinterpret_cast<RTCRayHitN*>(packets.data()), 16,
                       kPackets, sizeof(RTCRayHit16));
        hits += packets[0].hit.geomID[0] != RTC_INVALID_GEOMETRY_ID;
      }
    }
  }
  benchmark::DoNotOptimize(hits);
}

void Sizes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"w", "h", "threads", "scene"});
  for (int scene : {0, 1}) {
    for (int threads : {1, 2}) {
      b->Args({640, 480, threads, scene});
      b->Args({1280, 720, threads, scene});
    }
  }
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}

void TraceSizes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"w", "h", "scene"});
  for (int scene : {0, 1}) {
    b->Args({640, 480, scene});
    b->Args({1280, 720, scene});
  }
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}

BENCHMARK(BM_Render)->Apply(Sizes);
BENCHMARK(BM_RenderEncode)->Apply(Sizes);
BENCHMARK(BM_TraceOnly)->Apply(TraceSizes);
BENCHMARK(BM_TraceStream)->Apply(TraceSizes);
BENCHMARK(BM_Encode)->Args({640, 480})->Args({1280, 720})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace egoexo

BENCHMARK_MAIN();
