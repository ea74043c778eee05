// Ground speed (issue 6): the ground update per keyframe (candidates, RANSAC plane, patch,
// fusion and the rebuild of the changed tiles), against the RANSAC plane fit alone (the paper's
// part, the baseline in the same process); and SLAM + ground together over a synthetic dive, as
// the scene update rate (frames per second, the paper's Table 5). Run:
//   build/bin/bench_ground --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <map>

#include "demo_dive.h"
#include "egoexo/ground/ground_fusion.h"
#include "egoexo/ground/slam_input.h"
#include "egoexo/pipeline/metric_world.h"
#include "egoexo/renderer/eob.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/sim/dive.h"
#include "egoexo/sim/output.h"
#include "egoexo/sim/telemetry.h"
#include "egoexo/slam/slam_system.h"
#include "egoexo/telemetry/attitude.h"

namespace {

using namespace egoexo;  // NOLINT

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[static_cast<size_t>(q * (v.size() - 1))];
}

void BM_GroundUpdate(benchmark::State& state) {
  const Dive& d = MakeDive();
  std::vector<double> ms;
  for (auto _ : state) {
    ground::GroundFusion fusion(ground::GroundOptions{}, ground::ProjectorOf(d.camera),
                                ground::ImageSizeOf(d.camera));
    for (const auto& in : d.keyframes) ms.push_back(fusion.Process(in).ms);
  }
  state.counters["median_ms"] = Percentile(ms, 0.5);
  state.counters["p90_ms"] = Percentile(ms, 0.9);
  state.counters["keyframes"] = static_cast<double>(d.keyframes.size());
}
BENCHMARK(BM_GroundUpdate)->Unit(benchmark::kMillisecond);

// The baseline: RANSAC over the same keyframes' points (all of them as candidates).
void BM_PlaneFitOnly(benchmark::State& state) {
  const Dive& d = MakeDive();
  std::vector<double> ms;
  for (auto _ : state) {
    for (const auto& in : d.keyframes) {
      std::vector<Eigen::Vector3d> pts;
      for (const auto& p : in.points) pts.push_back(p.p_world);
      const auto t0 = std::chrono::steady_clock::now();
      auto fit = ground::FitGroundPlane(pts, ground::CameraUpWorld(in.T_world_cam),
                                        ground::PlaneOptions{});
      benchmark::DoNotOptimize(fit);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  state.counters["median_ms"] = Percentile(ms, 0.5);
}
BENCHMARK(BM_PlaneFitOnly)->Unit(benchmark::kMillisecond);

// SLAM (live: mapping in its thread), the EgoExo view (the ROV drawn into the frame 30 back and
// JPEG-encoded, one per frame) and the ground on every SLAM keyframe, in one thread: frames per
// second of scene update over the 240-frame dive (the paper's Table 5). First argument 0: SLAM
// without its contrast equalisation of dim frames; 1: as configured. Second argument 1: with the
// metric world (issue 21: each keyframe given to the gravity and scale estimator with the
// simulated telemetry until it converges, then the ground in metres); 0: without (the baseline,
// same process).
void BM_SlamPlusGround(benchmark::State& state) {
  const Dive& d = MakeDive();
  double wall_s = 0, ground_s = 0, metric_s = 0;
  size_t frames = 0, keyframes = 0, metric_keyframes = 0;
  const bool metric = state.range(1) == 1;
  for (auto _ : state) {
    slam::SlamOptions options;
    options.sync_mapping = false;
    if (state.range(0) == 0) options.contrast_clip_limit = 0;
    // Frames come as fast as the loop takes them, not at the camera's rate: a keyframe waiting
    // for mapping by the video clock (up to 3 frame periods) would time the waits (15-17 fps
    // measured so), not the work.
    options.mapping_wait_frames = 0;
    slam::SlamSystem slam(slam::CalibrationFromCameraModel(d.camera, 15), options);
    ground::GroundFusion fusion(ground::GroundOptions{}, ground::ProjectorOf(d.camera),
                                ground::ImageSizeOf(d.camera));
    RendererOptions render_options;
    render_options.num_threads = 1;
    EobCompositor eob(MakeProceduralRov().mesh, render_options);
    JpegCodec jpeg;
    ImageRgb8 composite;
    std::vector<uint8_t> bytes;
    pipeline::MetricWorldEstimator estimator({}, d.T_body_cam);
    pipeline::MetricWorld world;
    bool fixed = false;
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t k = 0; k < d.frames.size(); ++k) {
      const slam::FrameResult r = slam.Track(d.frames[k], d.t_s[k]);
      const size_t back = k >= 30 ? k - 30 : 0;
      eob.Compose(d.past, d.camera, d.T_world_cam[back], d.T_world_body[k], 1.0f, &composite);
      jpeg.Encode(composite, 85, &bytes);
      if (!r.keyframe) continue;
      auto in = ground::KeyframeInput(slam.Map().get(), r, d.frames[k]);
      if (!in) continue;
      if (metric) {
        const auto m0 = std::chrono::steady_clock::now();
        if (!fixed) {
          pipeline::MetricKeyframe mk;
          mk.t_s = d.t_s[k];
          mk.T_slam_cam = in->T_world_cam;
          for (const auto& p : in->points) mk.points_slam.push_back(p.p_world);
          const auto& row = d.telemetry[k];
          mk.depth_m = row.depth_m;
          mk.range_m = row.altitude_m;
          mk.q_world_body = Eigen::Quaterniond(telemetry::R_world_body_FromNedEuler(
              (*row.rpy_rad)[0], (*row.rpy_rad)[1], (*row.rpy_rad)[2]));
          estimator.Add(std::move(mk));
          world = estimator.Estimate();
          fixed = world.scale.converged;
          ++metric_keyframes;
        }
        in->T_world_cam = world.ToWorld(in->T_world_cam);
        for (auto& p : in->points) p.p_world = world.ToWorld(p.p_world);
        metric_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - m0).count();
      }
      ground_s += fusion.Process(*in).ms * 1e-3;
      ++keyframes;
    }
    wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    frames += d.frames.size();
  }
  state.counters["scene_update_fps"] = frames / wall_s;
  state.counters["ground_ms_per_keyframe"] = keyframes ? 1e3 * ground_s / keyframes : 0;
  state.counters["keyframes_per_frame"] = static_cast<double>(keyframes) / frames;
  if (metric) {
    state.counters["metric_ms_per_frame"] = 1e3 * metric_s / frames;
    state.counters["metric_ms_per_estimated_keyframe"] =
        metric_keyframes ? 1e3 * metric_s / metric_keyframes : 0;
  }
}
BENCHMARK(BM_SlamPlusGround)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
