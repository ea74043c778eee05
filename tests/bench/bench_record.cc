// Recording cost (issues 9 and 25): the recorder's writer thread keeping 300 camera frames
// (640x480 JPEGs of the synthetic dive, q85, with poses) into a new folder, without and with the
// live MCAP beside it (--record-mcap), in one process. Time per frame = the whole recording
// (started, fed, and closed: every file written and closed) / 300.
//   build/bin/bench_record --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "egoexo/renderer/jpeg.h"
#include "egoexo/sim/dive.h"
#include "recording.h"

namespace egoexo::server {
namespace {

constexpr int kFrames = 300;

// The scene states of kFrames frames of the lawnmower dive (10 distinct images, repeated).
const std::vector<std::shared_ptr<const SceneState>>& States() {
  static const auto states = [] {
    sim::DiveOptions o;
    o.render_threads = 0;
    sim::DiveSimulator dive(o);
    JpegCodec jpeg;
    std::vector<std::shared_ptr<const pipeline::EncodedFrame>> images;
    for (int k = 0; k < 10; ++k) {
      auto e = std::make_shared<pipeline::EncodedFrame>();
      jpeg.Encode(dive.Render(10 * k).image, 85, &e->jpeg);
      images.push_back(e);
    }
    std::vector<std::shared_ptr<const SceneState>> out;
    for (int k = 0; k < kFrames; ++k) {
      const sim::DiveFrame p = dive.Pose(k);
      auto f = std::make_shared<pipeline::CameraFrame>();
      f->number = k + 1;
      f->t_s = p.t_s;
      f->T_world_cam = p.T_world_cam;
      f->jpeg = images[k % images.size()];
      auto s = std::make_shared<SceneState>();
      s->camera = f;
      s->T_world_body = p.T_world_body;
      s->tracking_state = proto::SceneTracking::kTracking;
      out.push_back(s);
    }
    return out;
  }();
  return states;
}

void BM_Record(benchmark::State& state) {
  const bool mcap = state.range(0) != 0;
  const auto& states = States();
  const CameraModel camera = sim::DiveSimulator(sim::DiveOptions{}).camera();
  const auto root = std::filesystem::temp_directory_path() / "egoexo-bench-record";
  int run = 0;
  for (auto _ : state) {
    std::filesystem::remove_all(root);
    std::filesystem::create_directories(root);
    {
      Recorder recorder((root / ("dive" + std::to_string(run))).string(), "bench", camera,
                        mcap ? (root / "dive.mcap").string() : "");
      recorder.Start();
      for (const auto& s : states) recorder.Submit(s);
    }  // destroyed: the writer thread writes what is queued and closes every file
    ++run;
  }
  std::filesystem::remove_all(root);
  state.counters["ms_per_frame"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kFrames / 1e3,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Record)->ArgName("mcap")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace egoexo::server

BENCHMARK_MAIN();
