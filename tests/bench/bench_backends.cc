// Embree against EGL (OpenGL ES through EGL: llvmpipe here, a GPU's driver where there is one) on
// the same scenes: a textured terrain of 50k, 200k and 2M triangles with the ROV and its path,
// seen from an orbit camera at 640x480 and 1280x720 (the ROV moves every frame: a scene update
// per frame, as in a dive); the EOB composite (the ROV into a distorted 640x480 past frame); a
// ground tile's upload; and render + JPEG of four views one after the other against pipelined
// (Submit the next view, then encode the previous one).
//
// llvmpipe fixes its thread count when the process opens its first EGL display, so the thread
// count is a flag of this program, applied to both backends (run it once per count):
//   build/bin/bench_backends --threads 1
//   build/bin/bench_backends --threads 2
// On a machine with a GPU, `--egl-platform device` insists on its EGL device (the default, auto,
// takes a device where its driver is installed, else llvmpipe).
// Each EGL row also reports `vs_embree`: its time over the Embree row of the same scene, measured
// in this process.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>

#include "demo_scene.h"
#include "egoexo/renderer/eob.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/renderer/renderer.h"

namespace egoexo {
namespace {

int g_threads = 0;                          // --threads (0: all cores)
std::string g_egl_platform = "auto";        // --egl-platform (RendererOptions::egl_platform)
std::map<std::string, double> g_embree_ms;  // per scene, for the ratio

std::shared_ptr<const Texture> TerrainTexture() {
  static const auto texture = [] {
    auto tex = std::make_shared<Texture>();
    tex->width = tex->height = 1024;
    tex->rgb.resize(size_t{1024} * 1024 * 3);
    for (int y = 0; y < 1024; ++y) {
      for (int x = 0; x < 1024; ++x) {
        const float u = x / 1024.0f, v = y / 1024.0f;
        const float ripple = 0.5f + 0.5f * std::sin(90.0f * u + 8.0f * std::sin(20.0f * v));
        uint8_t* p = &tex->rgb[(size_t{1024} * y + x) * 3];
        p[0] = static_cast<uint8_t>(110 + 80 * ripple);
        p[1] = static_cast<uint8_t>(100 + 60 * ripple);
        p[2] = static_cast<uint8_t>(70 + 30 * ripple);
      }
    }
    return std::shared_ptr<const Texture>(tex);
  }();
  return texture;
}

// A 20 m square of rolling seabed with `triangles` triangles (two per cell).
std::shared_ptr<const Mesh> Terrain(int triangles) {
  static std::map<int, std::shared_ptr<const Mesh>> cache;
  auto& mesh = cache[triangles];
  if (!mesh) {
    const int cells = static_cast<int>(std::lround(std::sqrt(triangles / 2.0)));
    mesh = std::make_shared<const Mesh>(MakeHeightField(
        cells, cells, 20.0f / cells,
        [](float x, float y) {
          return 0.3f * std::sin(0.7f * x) * std::cos(0.5f * y) +
                 0.05f * std::sin(5.0f * x + 3 * y);
        },
        TerrainTexture(), Material{}));
  }
  return mesh;
}

std::unique_ptr<Renderer> MakeRenderer(RendererBackend backend, benchmark::State& state) {
  RendererOptions options;
  options.backend = backend;
  options.num_threads = g_threads;
  options.egl_platform = g_egl_platform;
  std::string why;
  auto r = CreateRenderer(options, &why);
  if (backend == RendererBackend::kEgl && r->name() != "egl") {
    state.SkipWithError(("EGL backend unavailable: " + why).c_str());
  }
  return r;
}

struct OrbitScene {
  std::unique_ptr<Renderer> renderer;
  int rov = -1;
  RenderCamera camera;
};

OrbitScene MakeOrbitScene(RendererBackend backend, int triangles, int width, int height,
                          benchmark::State& state) {
  OrbitScene s;
  s.renderer = MakeRenderer(backend, state);
  s.renderer->AddMesh(Terrain(triangles), Isometry3::Identity(), Renderer::Motion::kStatic);
  s.rov = s.renderer->AddMesh(MakeProceduralRov().mesh, Isometry3::Identity(),
                              Renderer::Motion::kMovable);
  std::vector<Eigen::Vector3f> path;
  for (int i = 0; i < 200; ++i) path.emplace_back(-8.0f + 0.04f * i, -1.0f + 0.01f * i, 0.9f);
  Material line;
  line.albedo = {1.0f, 0.55f, 0.1f};
  line.emission = 0.9f;
  s.renderer->AddMesh(std::make_shared<const Mesh>(MakeTube(path, 0.015f, 6, line)),
                      Isometry3::Identity(), Renderer::Motion::kMovable);
  s.camera = OrbitBenchCamera({0, 0, 0.8}, width, height);
  return s;
}

// The ROV of frame i: 2 mm further along x each frame (a scene update per frame), at height z_m.
Isometry3 RovPose(int i, double z_m = 0.8) {
  Isometry3 T = Isometry3::Identity();
  T.translation() = Eigen::Vector3d(0.002 * (i % 200), 0, z_m);
  return T;
}

void ReportRatio(benchmark::State& state, RendererBackend backend, const std::string& scene,
                 double seconds) {
  const double ms = 1e3 * seconds / std::max<int64_t>(1, state.iterations());
  if (backend == RendererBackend::kEmbree) {
    g_embree_ms[scene] = ms;
  } else if (g_embree_ms.count(scene)) {
    state.counters["vs_embree"] = ms / g_embree_ms[scene];
  }
  state.counters["ms"] = ms;
}

void BM_Orbit(benchmark::State& state) {
  const auto backend = static_cast<RendererBackend>(state.range(0));
  const int triangles = static_cast<int>(state.range(1));
  const int width = static_cast<int>(state.range(2)), height = static_cast<int>(state.range(3));
  OrbitScene s = MakeOrbitScene(backend, triangles, width, height, state);
  ImageRgb8 image;
  s.renderer->Render(s.camera, &image);  // warm up (BVH build, uploads)
  int i = 0;
  double seconds = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    s.renderer->SetMeshPose(s.rov, RovPose(i++));
    s.renderer->Render(s.camera, &image);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  ReportRatio(state, backend, "orbit " + std::to_string(triangles) + " " + std::to_string(width),
              seconds);
  state.SetLabel(s.renderer->device());
}

// bench_render's demo scene (the simulator's 40 m seabed, 142k triangles, 2048² texture, its
// guideline and the ROV; the design's measurement before any code used a scene like it).
void BM_DemoSeabed(benchmark::State& state) {
  const auto backend = static_cast<RendererBackend>(state.range(0));
  auto renderer = MakeRenderer(backend, state);
  const DemoScene scene = AddDemoScene(renderer.get(), 640, 480);
  const RenderCamera& camera = scene.camera;
  ImageRgb8 image;
  renderer->Render(camera, &image);
  int i = 0;
  double seconds = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    renderer->SetMeshPose(scene.rov, scene.T_world_body * RovPose(i++, 0.0));
    renderer->Render(camera, &image);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  ReportRatio(state, backend, "demo seabed", seconds);
}

void BM_Eob(benchmark::State& state) {
  const auto backend = static_cast<RendererBackend>(state.range(0));
  RendererOptions options;
  options.backend = backend;
  options.num_threads = g_threads;
  EobCompositor eob(MakeProceduralRov().mesh, options);
  CameraModel camera;
  camera.K = PinholeIntrinsics::FromHorizontalFov(80, 640, 480);
  camera.distortion.k1 = -0.2;
  camera.distortion.k2 = 0.05;
  ImageRgb8 past(640, 480), out;
  for (size_t k = 0; k < past.rgb.size(); ++k) past.rgb[k] = static_cast<uint8_t>(k * 7);
  const Isometry3 T_world_cam = LookAt({-1.2, 0.2, 0.5}, {0, 0, 0}, Eigen::Vector3d::UnitZ());
  int i = 0;
  double seconds = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    eob.Compose(past, camera, T_world_cam, RovPose(i++, 0.0), 1.0f, &out);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  ReportRatio(state, backend, "eob", seconds);
}

// A fused ground tile as the ground thread makes them: 32x32 cells, 64x64 texels.
void BM_AddTile(benchmark::State& state) {
  const auto backend = static_cast<RendererBackend>(state.range(0));
  auto renderer = MakeRenderer(backend, state);
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = 64;
  tex->rgb.assign(64 * 64 * 3, 128);
  const auto tile = std::make_shared<const Mesh>(MakeHeightField(
      32, 32, 0.04f, [](float x, float y) { return 0.01f * std::sin(10 * x + 7 * y); }, tex,
      Material{}));
  RenderCamera camera;
  camera.T_world_cam = LookAt({-1, -1, 1}, {0, 0, 0}, Eigen::Vector3d::UnitZ());
  camera.K = PinholeIntrinsics::FromVerticalFov(60, 64, 48);
  ImageRgb8 image;
  double seconds = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const int h = renderer->AddMesh(tile, Isometry3::Identity(), Renderer::Motion::kMovable);
    renderer->Render(camera, &image);  // the upload / BVH work is done by the next render
    renderer->RemoveMesh(h);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  ReportRatio(state, backend, "tile", seconds);
}

// Four 640x480 views of the 200k scene rendered and JPEG-encoded, as the render thread serves
// four clients: one after the other, or pipelined (range 1).
void BM_FourViewsEncoded(benchmark::State& state) {
  const auto backend = static_cast<RendererBackend>(state.range(0));
  const bool pipelined = state.range(1) != 0;
  OrbitScene s = MakeOrbitScene(backend, 200000, 640, 480, state);
  JpegCodec jpeg;
  std::vector<uint8_t> bytes;
  ImageRgb8 image;
  std::vector<RenderCamera> cameras;
  for (int k = 0; k < 4; ++k)
    cameras.push_back(OrbitBenchCamera({0, 0, 0.8}, 640, 480, 170 + 20 * k));
  int i = 0;
  double seconds = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    s.renderer->SetMeshPose(s.rov, RovPose(i++));
    if (pipelined) {
      s.renderer->Submit(cameras[0]);
      for (size_t k = 0; k < cameras.size(); ++k) {
        if (k + 1 < cameras.size()) s.renderer->Submit(cameras[k + 1]);
        s.renderer->Collect(&image);
        jpeg.Encode(image, 80, &bytes);
      }
    } else {
      for (const RenderCamera& c : cameras) {
        s.renderer->Render(c, &image);
        jpeg.Encode(image, 80, &bytes);
      }
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  ReportRatio(state, backend, std::string("four views ") + (pipelined ? "pipelined" : "serial"),
              seconds);
}

constexpr int kEmbree = static_cast<int>(RendererBackend::kEmbree);
constexpr int kEgl = static_cast<int>(RendererBackend::kEgl);

void OrbitArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"egl", "tris", "w", "h"});
  for (int tris : {50000, 200000, 2000000}) {
    for (const auto& [w, h] : {std::pair{640, 480}, std::pair{1280, 720}}) {
      for (int backend : {kEmbree, kEgl}) b->Args({backend, tris, w, h});
    }
  }
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}

BENCHMARK(BM_Orbit)->Apply(OrbitArgs);
BENCHMARK(BM_DemoSeabed)
    ->ArgName("egl")
    ->Arg(kEmbree)
    ->Arg(kEgl)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Eob)
    ->ArgName("egl")
    ->Arg(kEmbree)
    ->Arg(kEgl)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_AddTile)
    ->ArgName("egl")
    ->Arg(kEmbree)
    ->Arg(kEgl)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_FourViewsEncoded)
    ->ArgNames({"egl", "pipelined"})
    ->Args({kEmbree, 0})
    ->Args({kEmbree, 1})
    ->Args({kEgl, 0})
    ->Args({kEgl, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace egoexo

int main(int argc, char** argv) {
  // --threads N and --egl-platform auto|device|surfaceless: this program's own flags (taken out
  // before Google Benchmark sees the rest).
  for (int i = 1; i < argc;) {
    const bool threads = std::strcmp(argv[i], "--threads") == 0;
    const bool platform = std::strcmp(argv[i], "--egl-platform") == 0;
    if (!(threads || platform) || i + 1 >= argc) {
      ++i;
      continue;
    }
    if (threads) egoexo::g_threads = std::atoi(argv[i + 1]);
    if (platform) egoexo::g_egl_platform = argv[i + 1];
    for (int j = i; j + 2 <= argc; ++j) argv[j] = argv[j + 2];
    argc -= 2;
  }
  if (egoexo::g_egl_platform != "auto" && egoexo::g_egl_platform != "device" &&
      egoexo::g_egl_platform != "surfaceless") {
    std::fprintf(stderr, "--egl-platform must be auto, device or surfaceless, not '%s'\n",
                 egoexo::g_egl_platform.c_str());
    return 2;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
