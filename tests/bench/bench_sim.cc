// Synthetic dive frame generation (issue 3 goal: at least 60 frames/s at 640x480 on one core).
//   build/bin/bench_sim --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <string>

#include "egoexo/sim/dive.h"

namespace egoexo::sim {
namespace {

DiveSimulator& Simulator(const std::string& path) {
  static std::map<std::string, std::unique_ptr<DiveSimulator>> sims;
  auto& sim = sims[path];
  if (!sim) {
    DiveOptions o;
    o.path = path;
    o.render_threads = 1;
    sim = std::make_unique<DiveSimulator>(o);
  }
  return *sim;
}

// Frames 0, 10, 20, ... of the path, rendered with the full image formation, one thread.
void BM_DiveFrame(benchmark::State& state, const std::string& path) {
  DiveSimulator& sim = Simulator(path);
  int k = 0;
  for (auto _ : state) {
    DiveFrame f = sim.Render(k);
    benchmark::DoNotOptimize(f.image.rgb.data());
    k = (k + 10) % 3000;
  }
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK_CAPTURE(BM_DiveFrame, lawnmower, std::string("lawnmower"))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_DiveFrame, cave, std::string("cave"))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_DiveFrame, hover, std::string("hover"))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace egoexo::sim

BENCHMARK_MAIN();
