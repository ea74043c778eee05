// SLAM speed (issue 4): tracking time per 640x480 frame on one core, with local mapping in its
// own thread (live mode: tracking never waits for mapping), over a synthetic dive rendered
// beforehand. Reported: the median and p90 of Track() per frame, and the sequence's wall time
// per frame (whether the pipeline keeps up with 30 fps). The `_no_contrast` row is the baseline
// without the contrast equalisation before feature extraction (SlamOptions::contrast_clip_limit
// = 0), in the same process. `BM_GapBridgeLocate` is one placement by the AKAZE gap bridge
// (features of three frames, matching, triangulation, PnP): what a frame that tracking failed on,
// or that comes after a gap, pays on top of Track(); `BM_TrackLost` what a lost frame costs. Run:
//   build/bin/bench_slam --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <opencv2/imgproc.hpp>

#include "../../slam/src/gap_bridge.h"  // internal: benchmarked, not used through the public API
#include "egoexo/sim/dive.h"
#include "egoexo/sim/output.h"
#include "egoexo/slam/slam_system.h"

namespace {

using namespace egoexo;  // NOLINT

struct Sequence {
  std::vector<cv::Mat> frames;
  std::vector<double> t_s;
  std::vector<Isometry3> T_cam_world;  // the truth
  CameraModel camera;
  double fps = 30;
};

const Sequence& Dive(const std::string& path) {
  static std::map<std::string, Sequence> cache;
  auto it = cache.find(path);
  if (it != cache.end()) return it->second;
  sim::DiveOptions o;
  o.path = path;
  o.render_threads = 0;
  sim::DiveSimulator dive(o);
  Sequence s;
  s.camera = dive.camera();
  for (int k = 0; k < 240; ++k) {
    const sim::DiveFrame f = dive.Render(k);
    s.frames.push_back(sim::ToBgr(f.image));
    s.t_s.push_back(f.t_s);
    s.T_cam_world.push_back(f.T_world_cam.inverse());
  }
  return cache[path] = std::move(s);
}

void BM_Track(benchmark::State& state, const std::string& path, bool sync,
              double contrast_clip_limit = slam::SlamOptions{}.contrast_clip_limit) {
  const Sequence& seq = Dive(path);
  std::vector<double> ms;
  double wall_s = 0;
  size_t frames = 0;
  for (auto _ : state) {
    slam::SlamOptions options;
    options.sync_mapping = sync;
    options.contrast_clip_limit = contrast_clip_limit;
    // Frames come as fast as tracking takes them, not at a camera's rate: a keyframe waiting for
    // mapping by the video clock would make this the sync row. The paced 30 fps pipeline, waits
    // included, is tests/slam/slam_live_test.cc.
    options.mapping_wait_frames = 0;
    slam::SlamSystem slam(slam::CalibrationFromCameraModel(seq.camera, seq.fps), options);
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t k = 0; k < seq.frames.size(); ++k) {
      ms.push_back(slam.Track(seq.frames[k], seq.t_s[k]).track_ms);
    }
    wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    frames += seq.frames.size();
  }
  std::sort(ms.begin(), ms.end());
  state.counters["track_median_ms"] = ms[ms.size() / 2];
  state.counters["track_p90_ms"] = ms[ms.size() * 9 / 10];
  state.counters["wall_ms_per_frame"] = 1000 * wall_s / frames;
}

// Frame 130 placed from frames 100 and 110 (true poses): a 1 s gap at 30 fps.
void BM_GapBridgeLocate(benchmark::State& state) {
  const Sequence& seq = Dive("lawnmower");
  const slam::Calibration calib = slam::CalibrationFromCameraModel(seq.camera, seq.fps);
  cv::Mat gray[3];
  const int k[3] = {100, 110, 130};
  // Equalised as the SLAM gives them to the bridge (the dive's frames are dim: docs/SLAM.md).
  const cv::Ptr<cv::CLAHE> clahe = cv::createCLAHE(2.0, cv::Size(8, 8));
  for (int i = 0; i < 3; ++i) {
    cv::cvtColor(seq.frames[k[i]], gray[i], cv::COLOR_BGR2GRAY);
    clahe->apply(gray[i], gray[i]);
  }
  int placed = 0, runs = 0;
  for (auto _ : state) {
    slam::internal::GapBridge bridge(calib, cv::Mat(), {});  // no features cached
    const char* why = "";
    const auto T = bridge.Locate({1, gray[0], seq.T_cam_world[k[0]]},
                                 {2, gray[1], seq.T_cam_world[k[1]]}, 3, gray[2], &why);
    placed += T ? 1 : 0;
    ++runs;
  }
  state.counters["placed_fraction"] = runs ? static_cast<double>(placed) / runs : 0;
}
BENCHMARK(BM_GapBridgeLocate)->Unit(benchmark::kMillisecond);

// A camera lost for good: the lawnmower's first 60 frames mapped, then 60 frames of the cave
// dive (another world, 2 s: short of lost_new_map_s, so no new map), each of which tracking,
// relocalisation and the gap bridge fail on. Reported: Track()'s median over the lost frames,
// with the bridge's backoff (the default), without it (a try on every frame), and without the
// bridge (the baseline), in the same process.
void BM_TrackLost(benchmark::State& state, int bridge_failures_before_backoff, bool bridge) {
  const Sequence& mapped = Dive("lawnmower");
  const Sequence& elsewhere = Dive("cave");
  std::vector<double> ms;
  uint64_t tried = 0;
  for (auto _ : state) {
    slam::SlamOptions options;
    options.sync_mapping = true;
    options.bridge_gaps = bridge;
    options.bridge_failures_before_backoff = bridge_failures_before_backoff;
    slam::SlamSystem slam(slam::CalibrationFromCameraModel(mapped.camera, mapped.fps), options);
    for (int k = 0; k < 60; ++k) slam.Track(mapped.frames[k], mapped.t_s[k]);
    const uint64_t tried_before = slam.Stats().bridge_attempts;
    for (int k = 0; k < 60; ++k) {
      const slam::FrameResult r = slam.Track(elsewhere.frames[k], mapped.t_s[60 + k]);
      if (r.state == slam::TrackingState::kLost) ms.push_back(r.track_ms);
    }
    tried += slam.Stats().bridge_attempts - tried_before;
  }
  std::sort(ms.begin(), ms.end());
  state.counters["lost_frames"] = static_cast<double>(ms.size());
  state.counters["lost_median_ms"] = ms.empty() ? 0 : ms[ms.size() / 2];
  state.counters["bridge_tries"] = static_cast<double>(tried);
}
BENCHMARK_CAPTURE(BM_TrackLost, backoff, slam::SlamOptions{}.bridge_failures_before_backoff, true)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TrackLost, no_backoff, 1 << 30, true)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TrackLost, no_bridge, 3, false)->Iterations(1)->Unit(benchmark::kMillisecond);

BENCHMARK_CAPTURE(BM_Track, lawnmower_live, std::string("lawnmower"), false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Track, lawnmower_live_no_contrast, std::string("lawnmower"), false, 0.0)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Track, cave_live, std::string("cave"), false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Track, lawnmower_sync, std::string("lawnmower"), true)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
