// Monocular SLAM against ground truth (issue 4): synthetic dives (true poses known) and the real
// sequences in ../shared/data (KITTI road, EuRoC static camera). ATE after Sim(3) alignment.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>

#include "egoexo/sim/dive.h"
#include "egoexo/sim/output.h"
#include "egoexo/slam/calibration.h"
#include "egoexo/slam/evaluation.h"
#include "egoexo/slam/image_source.h"
#include "egoexo/slam/slam_system.h"

namespace egoexo::slam {
namespace {

std::string DataDir() {
  const char* src = std::getenv("EGOEXO_SOURCE_DIR");
  const std::string dir = std::string(src ? src : ".") + "/../shared/data";
  if (!std::filesystem::is_directory(dir)) {
    ADD_FAILURE() << "test data folder " << dir << " is missing (see ../shared/data/README.md)";
  }
  return dir;
}

// The synthetic lawnmower dive (the default world), rendered on the calling thread.
sim::DiveOptions Lawnmower() {
  sim::DiveOptions o;
  o.path = "lawnmower";
  o.render_threads = 0;
  return o;
}
// Offline processing: results independent of the machine's speed.
SlamOptions Offline() {
  SlamOptions options;
  options.sync_mapping = true;
  return options;
}

struct SlamRun {
  SlamStats stats;
  std::vector<StampedPose> estimate, truth;
  std::vector<FrameResult> results;  // per frame given, as tracked
};

// `skip(k)`: how many frames to leave out after frame k (none by default).
SlamRun RunDive(const std::string& path, uint32_t seed, int frames,
                const std::function<int(int)>& skip = nullptr) {
  sim::DiveOptions o;
  o.path = path;
  o.world.seabed.seed = seed;
  o.render_threads = 0;
  sim::DiveSimulator dive(o);
  SlamOptions options;
  options.sync_mapping = true;
  SlamSystem slam(CalibrationFromCameraModel(dive.camera(), o.camera.fps), options);
  SlamRun run;
  for (int k = 0; k < frames; k += 1 + (skip ? skip(k) : 0)) {
    const sim::DiveFrame f = dive.Render(k);
    const cv::Mat bgr = sim::ToBgr(f.image);
    run.results.push_back(slam.Track(bgr, f.t_s));
    run.truth.push_back({f.t_s, f.T_world_cam});
  }
  run.estimate = slam.FinalTrajectory();
  run.stats = slam.Stats();
  return run;
}

void ExpectAccurate(const SlamRun& run, const std::string& what) {
  const SlamStats& s = run.stats;
  const double tracked =
      static_cast<double>(s.tracking + s.relocalized) / (s.frames - s.initializing);
  const AteResult ate = ComputeAte(run.truth, run.estimate, 0.005, true);
  std::printf(
      "%s: init %lu frames, tracked %.1f %% after, ATE %.4f m = %.3f %% of %.2f m, maps %lu\n",
      what.c_str(), static_cast<unsigned long>(s.initializing), 100 * tracked, ate.rmse_m,
      ate.rmse_percent_of_path(), ate.gt_path_length_m, static_cast<unsigned long>(s.maps_started));
  EXPECT_LT(s.initializing, 60u) << what;  // initialised within 2 s of video
  EXPECT_GE(tracked, 0.95) << what;
  EXPECT_LE(ate.rmse_percent_of_path(), 1.0) << what;
  EXPECT_EQ(s.maps_started, 1u) << what;
}

TEST(SlamSynthetic, LawnmowerTwoSeeds) {
  for (uint32_t seed : {7u, 3u})
    ExpectAccurate(RunDive("lawnmower", seed, 240), "lawnmower seed " + std::to_string(seed));
}

TEST(SlamSynthetic, CaveTwoSeeds) {
  for (uint32_t seed : {7u, 3u})
    ExpectAccurate(RunDive("cave", seed, 240), "cave seed " + std::to_string(seed));
}

// Frames that do not come evenly, as from a live camera that drops frames while SLAM is busy:
// after each frame 0, 0, 3, 8 or 12 are left out at random (up to 0.4 s of video), so the last
// motion must be carried over a different time. Three drop patterns: 11 drifted to 10 % before
// the velocity was also tried scaled by the time between frames (docs/SLAM.md, Tracking
// predictions); 5 drifted to 13 % (its orientation, from a weak planar start) until the dim
// frames were contrast-equalised; 3 did neither.
TEST(SlamSynthetic, LawnmowerWithDroppedFrames) {
  for (uint32_t pattern : {11u, 5u, 3u}) {
    std::mt19937 rng(pattern);  // the patterns are libstdc++'s uniform_int_distribution's
    const int skips[] = {0, 0, 3, 8, 12};
    const SlamRun run = RunDive("lawnmower", 7, 450, [&](int) {
      return skips[std::uniform_int_distribution<int>(0, 4)(rng)];
    });
    ExpectAccurate(run, "lawnmower seed 7, drop pattern " + std::to_string(pattern));
    EXPECT_LT(run.truth.size(), 120u);  // about a sixth of the 450 frames given
  }
}

// The ROV's dive as a pilot flies it: level at 2.5 m above the seabed in dark water (grey levels
// 13-37 of 255), pitching down and gliding to the floor until the lamps blow the image out (from
// about frame 530) and it stops (frame 601). Without contrast equalisation (egoexo-slam
// --contrast 0) the map started only after 274 frames, and drifted to 2.3 % (docs/SLAM.md,
// "Dim images contrast-equalised").
TEST(SlamSynthetic, DarkDiveDownToTheFloor) {
  const SlamRun run = RunDive("dive", 7, 720);
  const SlamStats& s = run.stats;
  const AteResult ate = ComputeAte(run.truth, run.estimate, 0.005, true);
  const auto first_pose = std::find_if(run.results.begin(), run.results.end(),
                                       [](const FrameResult& r) { return r.has_pose; });
  const long first = first_pose - run.results.begin();
  std::printf(
      "dark dive: first pose at frame %ld, %zu poses in the largest map, ATE %.4f m = "
      "%.3f %% of %.2f m, maps %lu\n",
      first, run.estimate.size(), ate.rmse_m, ate.rmse_percent_of_path(), ate.gt_path_length_m,
      static_cast<unsigned long>(s.maps_started));
  EXPECT_LT(first, 60);  // within 2 s of dark video
  EXPECT_GE(s.frames_equalised, 360u) << "the dark frames are contrast-equalised";
  EXPECT_GE(run.estimate.size(), 450u);
  EXPECT_LE(ate.rmse_percent_of_path(), 1.0);
  // A blown-out image has nothing to track: no pose is invented for it.
  for (size_t k = 560; k < run.results.size(); ++k) {
    EXPECT_FALSE(run.results[k].has_pose) << "frame " << k << " (a white image) has a pose";
  }
}

SlamRun RunSequence(const std::string& list_or_dir, const std::string& calib, double fps,
                    SlamOptions options = {}) {
  const Calibration c = LoadCalibration(calib);
  options.sync_mapping = true;
  SlamSystem slam(c, options);
  ImageSource source = ImageSource::Open(list_or_dir, fps);
  SlamRun run;
  for (;;) {
    Expected<SourceFrame> f = source.Next();
    if (!f) break;
    slam.Track(f->image_bgr, f->t_s);
  }
  run.estimate = slam.FinalTrajectory();
  run.stats = slam.Stats();
  return run;
}

TEST(SlamReal, KittiRoadUnderOnePercent) {
  const std::string d = DataDir() + "/kitti-odometry-00-f0-90";
  SlamRun run = RunSequence(d + "/rgb.txt", d + "/calib.yaml", 0);
  run.truth = ReadTumTrajectory(d + "/groundtruth.txt");
  const AteResult ate = ComputeAte(run.truth, run.estimate, 0.02, true);
  std::printf("KITTI 00 f0-90: %zu of %zu frames with a pose, ATE %.3f m = %.3f %% of %.1f m\n",
              run.estimate.size(), run.truth.size(), ate.rmse_m, ate.rmse_percent_of_path(),
              ate.gt_path_length_m);
  EXPECT_GE(run.estimate.size(), 0.95 * run.truth.size());  // DSO: 93 %
  EXPECT_LE(ate.rmse_percent_of_path(), 0.5);  // the bound is 1 %; DSO gets 0.19 %
  EXPECT_EQ(run.stats.frames_equalised, 0u) << "a well-exposed road is taken as it is";
}

// SUBVO's tiled pool at 1 Hz with gaps of up to 14 s: the hard case (docs/SLAM.md). Guards what
// has been won, not the goal (SUBVO's 7 cm over the whole path is not reached): 6 maps and 81 %
// tracked before both predictions were tried and matches were ratio-tested in the frame, 3 maps
// and 88 % after; with the gap bridge, longer maps than without it in the same process.
TEST(SlamReal, SubvoPoolLongerMapsWithTheGapBridge) {
  const std::string d = DataDir() + "/subvo";
  const std::string mask_path = (std::filesystem::temp_directory_path() /
                                 ("egoexo_subvo_mask_" + std::to_string(::getpid()) + ".png"))
                                    .string();
  cv::Mat mask(720, 1280, CV_8U, cv::Scalar(255));
  mask(cv::Rect(0, 0, 360, 40)).setTo(0);  // the burnt-in date and time
  ASSERT_TRUE(cv::imwrite(mask_path, mask));
  SlamOptions options;
  options.mask_path = mask_path;
  SlamOptions no_bridge = options;
  no_bridge.bridge_gaps = false;
  SlamRun run = RunSequence(d + "/rgb.txt", d + "/calibration_estimated.yaml", 0, options);
  const SlamRun baseline =
      RunSequence(d + "/rgb.txt", d + "/calibration_estimated.yaml", 0, no_bridge);
  std::filesystem::remove(mask_path);
  run.truth = ReadTumTrajectory(d + "/groundtruth_positions.txt");
  const SlamStats& s = run.stats;
  const double tracked =
      static_cast<double>(s.tracking + s.relocalized) / (s.frames - s.initializing);
  // Positions only (the truth has no orientation); its timestamps are whole seconds. One
  // alignment over the largest map, and one per stretch between the truth's gaps (across them
  // the truth is interpolated per frame index: docs/SLAM.md, SUBVO).
  const AteResult ate = ComputeAte(run.truth, run.estimate, 0.5, true);
  std::vector<double> sq;
  for (const StretchAte& st : ComputeAteByStretch(run.truth, run.estimate, 1.5, 10, 0.5, true)) {
    for (size_t k = 0; k < st.ate.matched; ++k) sq.push_back(st.ate.rmse_m * st.ate.rmse_m);
  }
  double pooled = 0;
  for (double v : sq) pooled += v / sq.size();
  pooled = std::sqrt(pooled);
  std::printf(
      "SUBVO: maps %lu (%lu restarts kept in their map, %lu frames bridged), tracked %.1f %% after "
      "init, largest map %zu frames (without the bridge %lu maps, %zu), ATE %.3f m over it, "
      "%.4f m pooled over %zu poses in stretches\n",
      static_cast<unsigned long>(s.maps_started), static_cast<unsigned long>(s.maps_continued),
      static_cast<unsigned long>(s.frames_bridged), 100 * tracked, run.estimate.size(),
      static_cast<unsigned long>(baseline.stats.maps_started), baseline.estimate.size(), ate.rmse_m,
      pooled, sq.size());
  // The outcome on this sequence is chaotic (a mask a few pixels larger gives 1 to 3 maps, the
  // largest 87 to 188 frames, docs/SLAM.md): bounds that hold across it. Without the bridge:
  // 3 to 5 maps, the largest 72 to 76 frames.
  EXPECT_GT(s.frames_bridged, 20u);
  EXPECT_LE(s.maps_started, 3u);
  EXPECT_GE(tracked, 0.82);
  EXPECT_GE(run.estimate.size(), 85u);
  EXPECT_GE(run.estimate.size(), baseline.estimate.size() + 10);
  EXPECT_LE(pooled, 0.03);
  EXPECT_LE(ate.rmse_m, 0.30);
}

TEST(SlamReal, EurocStaticCameraMakesNoMap) {
  const std::string d = DataDir() + "/euroc-v101-micro/cam0";
  const SlamRun run = RunSequence(d + "/data", d + "/sensor.yaml", 20.0);
  EXPECT_EQ(run.stats.frames, 95u);
  EXPECT_EQ(run.stats.initializing, run.stats.frames)
      << "a map was made from a camera that did not move";
  EXPECT_TRUE(run.estimate.empty());
}

}  // namespace
}  // namespace egoexo::slam

namespace egoexo::slam {
namespace {

// The camera is covered for a second (black frames), then sees the dive again from further on:
// tracking is lost, then relocalised in the same map, with poses that still agree with the
// truth. A camera that then shows another place for long starts a new map and says so.
TEST(SlamSynthetic, RelocalisesAfterLossThenStartsANewMapAnnounced) {
  const sim::DiveOptions o = Lawnmower();
  sim::DiveSimulator dive(o);
  SlamSystem slam(CalibrationFromCameraModel(dive.camera(), o.camera.fps), Offline());
  std::vector<StampedPose> truth, live;
  double t = 0;
  const double dt = 1.0 / o.camera.fps;
  for (int k = 0; k < 120; ++k, t += dt) {  // map the first 4 s
    const sim::DiveFrame f = dive.Render(k);
    const FrameResult r = slam.Track(sim::ToBgr(f.image), t);
    truth.push_back({t, f.T_world_cam});
  }
  ASSERT_EQ(slam.Stats().maps_started, 1u);
  const cv::Mat black(o.camera.height, o.camera.width, CV_8UC3, cv::Scalar(0, 0, 0));
  bool lost = false;
  const uint64_t tried_before = slam.Stats().bridge_attempts;
  for (int k = 0; k < 30; ++k, t += dt) lost |= slam.Track(black, t).state == TrackingState::kLost;
  EXPECT_TRUE(lost);
  // The gap bridge backs off: 3 tries, then after 2, 4, 8 and 16 frames (not one per frame).
  const uint64_t tried = slam.Stats().bridge_attempts - tried_before;
  EXPECT_GE(tried, 3u);
  EXPECT_LE(tried, 8u);
  // Back over ground already mapped (frames 60 onwards were seen before the cover).
  bool relocalized = false;
  int tracked_after = 0;
  for (int k = 60; k < 150; ++k, t += dt) {
    const sim::DiveFrame f = dive.Render(k);
    const FrameResult r = slam.Track(sim::ToBgr(f.image), t);
    relocalized |= r.state == TrackingState::kRelocalized;
    EXPECT_FALSE(r.new_map) << "frame " << k;
    if (r.has_pose)
      ++tracked_after, truth.push_back({t, f.T_world_cam}), live.push_back({t, r.T_world_cam});
  }
  EXPECT_TRUE(relocalized);
  EXPECT_GE(tracked_after, 80);
  EXPECT_EQ(slam.Stats().maps_started, 1u);
  // The poses after relocalisation are in the same map: aligned with the truth they still fit.
  const std::vector<StampedPose> final_trajectory = slam.FinalTrajectory();
  const AteResult ate = ComputeAte(truth, final_trajectory, 0.005, true);
  EXPECT_GE(ate.matched, 190u);
  EXPECT_LE(ate.rmse_percent_of_path(), 1.0) << ate.rmse_m;

  // Now another place (the cave world) for longer than lost_new_map_s and _frames: a new map,
  // announced on the frame that starts it.
  sim::DiveOptions other = o;
  other.path = "cave";
  other.world.seabed.seed = 11;
  sim::DiveSimulator elsewhere(other);
  bool announced = false;
  uint32_t map_id = 0;
  for (int k = 0; k < 200 && !announced; ++k, t += dt) {
    const FrameResult r = slam.Track(sim::ToBgr(elsewhere.Render(k).image), t);
    announced |= r.new_map;
    map_id = r.map_id;
  }
  EXPECT_TRUE(announced);
  EXPECT_EQ(map_id, 1u);
  EXPECT_EQ(slam.Stats().maps_started, 2u);
}

// Each map point against the true surfaces (the seabed, its rocks, the pipe and the guideline),
// along the ray from a keyframe that sees it: |distance to the point - distance to the first
// surface hit| in metres, the map taken into the true world by `to_true` (a point's error is
// along its viewing ray, where a monocular depth is uncertain).
std::vector<double> DepthErrors(const MapSnapshot& map, const Sim3& to_true,
                                sim::DiveSimulator& dive) {
  std::map<uint64_t, Eigen::Vector3d> p_true;
  for (const MapPointInfo& p : map.points) p_true[p.id] = to_true.Apply(p.p_world);
  std::set<uint64_t> seen;
  std::vector<double> error_m;
  for (const KeyFrameInfo& kf : map.keyframes) {
    const Eigen::Vector3d c = to_true.Apply(kf.T_world_cam.translation());
    for (const uint64_t id : kf.point_ids) {
      const auto it = p_true.find(id);
      if (it == p_true.end() || !seen.insert(id).second) continue;
      const Eigen::Vector3d ray = it->second - c;
      const auto t = dive.renderer().Intersect(c.cast<float>(), ray.normalized().cast<float>());
      if (t) error_m.push_back(std::abs(ray.norm() - *t));
    }
  }
  std::sort(error_m.begin(), error_m.end());
  return error_m;
}

// Mapping with the poses held fixed (issue 25): with the synthetic dive's true poses given, every
// pose stays as given, and the points are as close to the true surfaces as our own SLAM's map
// (aligned to the truth by the Sim(3) of its trajectory) on the same frames.
TEST(SlamSynthetic, TrackWithPoseMapsAsWellAsOurSlamAlongTheGivenPoses) {
  const sim::DiveOptions o = Lawnmower();
  sim::DiveSimulator dive(o);
  const Calibration calib = CalibrationFromCameraModel(dive.camera(), o.camera.fps);
  SlamSystem given(calib, Offline()), ours(calib, Offline());
  std::vector<StampedPose> truth;
  int keyframes = 0;
  for (int k = 0; k < 150; ++k) {
    const sim::DiveFrame f = dive.Render(k);
    const cv::Mat bgr = sim::ToBgr(f.image);
    const FrameResult r = given.TrackWithPose(bgr, f.t_s, f.T_world_cam);
    ASSERT_TRUE(r.has_pose);
    EXPECT_TRUE(r.T_world_cam.isApprox(f.T_world_cam, 1e-12));
    keyframes += r.keyframe;
    ours.Track(bgr, f.t_s);
    truth.push_back({f.t_s, f.T_world_cam});
  }
  EXPECT_GE(keyframes, 10);
  // The final trajectory is the given one (no keyframe moved).
  const std::vector<StampedPose> final_poses = given.FinalTrajectory();
  ASSERT_EQ(final_poses.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i)
    EXPECT_LT(
        (final_poses[i].T_world_cam.translation() - truth[i].T_world_cam.translation()).norm(),
        1e-9);
  const std::vector<double> e_given = DepthErrors(*given.Map(), Sim3{}, dive);
  const Sim3 ours_to_true = ComputeAte(truth, ours.FinalTrajectory(), 0.005, true).alignment;
  const std::vector<double> e_ours = DepthErrors(*ours.Map(), ours_to_true, dive);
  ASSERT_GE(e_given.size(), 500u);
  ASSERT_GE(e_ours.size(), 100u);
  const auto at = [](const std::vector<double>& e, double q) {
    return e[size_t(q * (e.size() - 1))];
  };
  std::printf(
      "TrackWithPose: %d keyframes, %zu points; depth error median %.4f m, p75 %.4f; our SLAM's "
      "map: %zu points, median %.4f m, p75 %.4f\n",
      keyframes, e_given.size(), at(e_given, 0.5), at(e_given, 0.75), e_ours.size(),
      at(e_ours, 0.5), at(e_ours, 0.75));
  EXPECT_LT(at(e_given, 0.5), 1.1 * at(e_ours, 0.5));
  EXPECT_LT(at(e_given, 0.75), 1.1 * at(e_ours, 0.75));
  EXPECT_GE(e_given.size(), e_ours.size() * 9 / 10);  // as many points
}

}  // namespace
}  // namespace egoexo::slam
