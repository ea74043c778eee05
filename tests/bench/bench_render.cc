// Render + JPEG encode per frame of the demo scene (seabed, guideline, ROV) from an orbit camera
// behind the ROV, at 640x480 and 1280x720, with 1 and 2 render threads.
//   build/bin/bench_render --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include "egoexo/renderer/jpeg.h"
#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/renderer/renderer.h"
#include "egoexo/sim/path.h"
#include "egoexo/sim/seabed.h"

namespace egoexo {
namespace {

const sim::Seabed& DemoSeabed() {
  static const sim::Seabed seabed{sim::SeabedOptions{}};
  return seabed;
}

struct Scene {
  std::unique_ptr<Renderer> renderer;
  RenderCamera camera;
};

Scene MakeScene(int threads, int width, int height) {
  Scene s;
  RendererOptions options;
  options.num_threads = threads;
  s.renderer = CreateEmbreeRenderer(options);
  const sim::Seabed& seabed = DemoSeabed();
  s.renderer->AddMesh(seabed.mesh(), Isometry3::Identity());
  s.renderer->AddMesh(seabed.guideline(), Isometry3::Identity());
  const sim::LawnmowerSurvey survey(seabed, {});
  const Isometry3 T_world_body = survey.T_world_body(20.0);
  s.renderer->AddMesh(MakeProceduralRov().mesh, T_world_body);
  OrbitParams orbit;
  orbit.target_world = T_world_body.translation();
  orbit.yaw_deg = 200;
  orbit.pitch_deg = 25;
  orbit.distance_m = 2.5;
  s.camera.T_world_cam = OrbitPose(orbit);
  s.camera.K = PinholeIntrinsics::FromVerticalFov(60, width, height);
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
BENCHMARK(BM_Encode)->Args({640, 480})->Args({1280, 720})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace egoexo

BENCHMARK_MAIN();
