// Render + JPEG encode per frame of the demo scene (seabed, guideline, ROV) from an orbit camera
// behind the ROV, at 640x480 and 1280x720, with 1 and 2 render threads.
//   build/bin/bench_render --benchmark_min_time=2
#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>

#include <limits>

#include "demo_scene.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/renderer/renderer.h"
#include "egoexo/sim/path.h"
#include "egoexo/sim/seabed.h"

namespace egoexo {
namespace {

struct Scene {
  std::unique_ptr<Renderer> renderer;
  RenderCamera camera;
};

Scene MakeScene(int threads, int width, int height) {
  Scene s;
  RendererOptions options;
  options.num_threads = threads;
  s.renderer = CreateEmbreeRenderer(options);
  s.camera = AddDemoScene(s.renderer.get(), width, height).camera;
  return s;
}

void BM_Render(benchmark::State& state) {
  Scene s = MakeScene(state.range(2), state.range(0), state.range(1));
  ImageRgb8 image;
  for (auto _ : state) s.renderer->Render(s.camera, &image);
  state.counters["Mrays/s"] = benchmark::Counter(
      static_cast<double>(state.range(0) * state.range(1)) * state.iterations() / 1e6,
      benchmark::Counter::kIsRate);
}

void BM_RenderEncode(benchmark::State& state) {
  Scene s = MakeScene(state.range(2), state.range(0), state.range(1));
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
  Scene s = MakeScene(1, state.range(0), state.range(1));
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
// overhead of our renderer, measured in the same process.
void BM_TraceOnly(benchmark::State& state) {
  const int width = state.range(0), height = state.range(1);
  const Scene s = MakeScene(1, width, height);
  const Mesh& mesh = *DemoSeabed().mesh();
  RTCDevice device = rtcNewDevice(nullptr);
  RTCScene scene = rtcNewScene(device);
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, mesh.positions.size()));
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    for (int k = 0; k < 3; ++k) v[3 * i + k] = mesh.positions[i][k];
  }
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, mesh.triangles.size()));
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) idx[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene);
  const Eigen::Matrix3f R = s.camera.T_world_cam.linear().cast<float>();
  const Eigen::Vector3f o = s.camera.T_world_cam.translation().cast<float>();
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  int64_t hits = 0;
  for (auto _ : state) {
    for (int py = 0; py < height; py += 4) {
      for (int px = 0; px < width; px += 4) {
        alignas(64) RTCRayHit16 r;
        alignas(64) int valid[16];
        for (int i = 0; i < 16; ++i) {
          valid[i] = -1;
          const Eigen::Vector3f d =
              R * s.camera.K.Unproject({px + i % 4, py + i / 4}).cast<float>();
          r.ray.org_x[i] = o.x(), r.ray.org_y[i] = o.y(), r.ray.org_z[i] = o.z();
          r.ray.dir_x[i] = d.x(), r.ray.dir_y[i] = d.y(), r.ray.dir_z[i] = d.z();
          r.ray.tnear[i] = 0, r.ray.tfar[i] = std::numeric_limits<float>::infinity();
          r.ray.time[i] = 0, r.ray.mask[i] = ~0u, r.ray.flags[i] = 0, r.ray.id[i] = i;
          r.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect16(valid, scene, &context, &r);
        hits += r.hit.geomID[0] != RTC_INVALID_GEOMETRY_ID;
      }
    }
  }
  benchmark::DoNotOptimize(hits);
  rtcReleaseScene(scene);
  rtcReleaseDevice(device);
}

void Sizes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"w", "h", "threads"});
  for (int threads : {1, 2}) {
    b->Args({640, 480, threads});
    b->Args({1280, 720, threads});
  }
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}

BENCHMARK(BM_Render)->Apply(Sizes);
BENCHMARK(BM_RenderEncode)->Apply(Sizes);
BENCHMARK(BM_TraceOnly)
    ->Args({640, 480})
    ->Args({1280, 720})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Encode)->Args({640, 480})->Args({1280, 720})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace egoexo

BENCHMARK_MAIN();
