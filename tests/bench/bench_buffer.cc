// Memory of the EOB frame buffer (issue 5): n buffered 640x480 camera frames of the synthetic
// dive, kept as their JPEGs (q85), against raw RGB frames. The paper reports 65, 142, 301, 455
// and 609 MB for 50-400 frames; the goal here is at most 40 MB for 400.
//   build/bin/bench_buffer
#include <benchmark/benchmark.h>

#include <vector>

#include "egoexo/pipeline/ingest_steps.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/sim/dive.h"
#include "frame_history.h"

namespace egoexo::server {
namespace {

// 400 consecutive camera frames of the lawnmower dive, rendered and encoded once.
const std::vector<std::shared_ptr<const CameraFrame>>& Frames() {
  static const auto frames = [] {
    sim::DiveOptions o;
    o.render_threads = 0;
    sim::DiveSimulator sim(o);
    JpegCodec jpeg;
    std::vector<std::shared_ptr<const CameraFrame>> out;
    for (int k = 0; k < 400; ++k) {
      const sim::DiveFrame f = sim.Render(k);
      // The server's own path (EncodeCameraFrame), so that what is measured is what it keeps:
      // until 2026-12-22 this benchmark shrank each JPEG itself while the server's kept the
      // encoder's worst-case capacity (0.9 MB a frame), which it therefore never saw.
      pipeline::CameraFrameInfo info;
      info.number = static_cast<uint64_t>(k + 1);
      info.t_s = f.t_s;
      info.T_world_cam = f.T_world_cam;
      info.quality = 85;
      auto frame = pipeline::EncodeCameraFrame(jpeg, f.image, info);
      out.push_back(std::move(frame));
    }
    return out;
  }();
  return frames;
}

void BM_BufferMemory(benchmark::State& state) {
  const size_t n = static_cast<size_t>(state.range(0));
  const auto& frames = Frames();
  FrameHistoryOptions options;
  options.capacity = n;
  std::shared_ptr<const FrameHistory> history;
  for (auto _ : state) {
    history = nullptr;
    for (size_t k = 0; k < n; ++k) history = FrameHistory::Admit(history, frames[k], options);
  }
  const double mb = history->bytes() / (1024.0 * 1024.0);
  const double raw_mb = n * 640.0 * 480 * 3 / (1024.0 * 1024.0);
  state.counters["frames"] = static_cast<double>(history->size());
  state.counters["MB"] = mb;
  state.counters["raw_MB"] = raw_mb;
  state.counters["raw/jpeg"] = raw_mb / mb;
}

BENCHMARK(BM_BufferMemory)
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(300)
    ->Arg(400)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace egoexo::server

BENCHMARK_MAIN();
