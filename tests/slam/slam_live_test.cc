// Live mode (issue 4): local mapping in its own thread does not hold tracking back; frames arrive
// at the camera's rate (15 fps, the demo's camera; 30 fps, the video rate) as they would
// from a live camera, and the pipeline keeps up (it prints how far behind the last frame it
// finished). The map must stay as good as in the reproducible mode. Runs alone (RUN_SERIAL): it
// measures a real-time pipeline and must not share the two cores with other tests.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "egoexo/sim/dive.h"
#include "egoexo/sim/output.h"
#include "egoexo/slam/evaluation.h"
#include "egoexo/slam/slam_system.h"

namespace egoexo::slam {
namespace {

// Renders `frames` frames of the lawnmower at `fps` first (the renderer must not compete with
// SLAM), then feeds them at their timestamps and checks tracking and accuracy.
void RunLive(const char* path, double fps, int frames_count) {
  sim::DiveOptions o;
  o.path = path;
  o.camera.fps = fps;
  o.render_threads = 0;
  sim::DiveSimulator dive(o);
  std::vector<cv::Mat> frames;
  std::vector<StampedPose> truth;
  for (int k = 0; k < frames_count; ++k) {
    const sim::DiveFrame f = dive.Render(k);
    frames.push_back(sim::ToBgr(f.image));
    truth.push_back({f.t_s, f.T_world_cam});
  }
  SlamOptions options;
  options.sync_mapping = false;
  SlamSystem slam(CalibrationFromCameraModel(dive.camera(), o.camera.fps), options);
  const auto start = std::chrono::steady_clock::now();
  std::vector<double> track_ms;
  for (size_t k = 0; k < frames.size(); ++k) {
    std::this_thread::sleep_until(
        start + std::chrono::microseconds(static_cast<int64_t>(truth[k].t_s * 1e6)));
    track_ms.push_back(slam.Track(frames[k], truth[k].t_s).track_ms);
  }
  const double lag_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() -
      truth.back().t_s;
  slam.Flush();
  const SlamStats s = slam.Stats();
  const AteResult ate = ComputeAte(truth, slam.FinalTrajectory(), 0.005, true);
  std::sort(track_ms.begin(), track_ms.end());
  std::printf(
      "live %s %.0f fps: tracked %lu of %lu, ATE %.4f m = %.3f %% of %.2f m, median track %.1f ms, "
      "keyframes %lu, BA runs %lu, behind the last frame by %.3f s\n",
      path, fps, static_cast<unsigned long>(s.tracking + s.relocalized),
      static_cast<unsigned long>(s.frames), ate.rmse_m, ate.rmse_percent_of_path(),
      ate.gt_path_length_m, track_ms[track_ms.size() / 2],
      static_cast<unsigned long>(s.keyframes_made), static_cast<unsigned long>(s.local_ba_runs),
      lag_s);
  EXPECT_GE(static_cast<double>(s.tracking + s.relocalized) / (s.frames - s.initializing), 0.95);
  EXPECT_LE(ate.rmse_percent_of_path(), 1.0);
  EXPECT_EQ(s.maps_started, 1u);
}

TEST(SlamLive, FifteenFramesPerSecondWithMappingInParallel) { RunLive("lawnmower", 15, 150); }

// The speed goal: the whole pipeline keeps up with 30 fps video on 2 cores.
TEST(SlamLive, ThirtyFramesPerSecondWithMappingInParallel) { RunLive("lawnmower", 30, 300); }
TEST(SlamLive, ThirtyFramesPerSecondInTheCave) { RunLive("cave", 30, 300); }

}  // namespace
}  // namespace egoexo::slam
