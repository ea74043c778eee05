// The metric world estimator against the truth: its pure pieces on exact geometry, then the whole
// estimator on our SLAM's keyframes over synthetic dives with the simulator's noisy telemetry
// (seeds used nowhere else), with the goals: scale within 2 % within 20 s of
// initialisation from the altimeter, within 5 % from depth alone on the dive path, world up
// within 1° of gravity.
#include "egoexo/pipeline/metric_world.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "egoexo/pipeline/frame_source.h"
#include "egoexo/pipeline/pose_source.h"
#include "egoexo/sim/dive.h"
#include "egoexo/sim/telemetry.h"
#include "egoexo/slam/evaluation.h"
#include "egoexo/telemetry/attitude.h"

namespace egoexo::pipeline {
namespace {

constexpr double kDeg = M_PI / 180.0;

TEST(MetricWorld, AltimeterScaleSolvesTheBeamExactly) {
  // SLAM units are 1/2.5 m. The camera 2 m (0.8 u) above a tilted plane; the sonar 0.3 m behind
  // and 0.1 m below the camera, the beam 10° off vertical.
  const double s = 2.5;
  ground::Plane plane;
  plane.n = Eigen::Vector3d(0.1, 0.05, 1).normalized();
  plane.d = -0.2;
  const Eigen::Vector3d c(0.3, -0.2, 0);
  const Eigen::Vector3d c_on_plane = c - plane.SignedDistance(c) * plane.n;
  const Eigen::Vector3d camera = c_on_plane + (2.0 / s) * plane.n;
  const Eigen::Vector3d offset_m(-0.3, 0, -0.1);
  const Eigen::Vector3d beam =
      Eigen::AngleAxisd(10 * kDeg, Eigen::Vector3d::UnitX()) * -Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d sonar = camera + offset_m / s;
  const double t = -plane.SignedDistance(sonar) / plane.n.dot(beam);  // SLAM units
  const auto estimated = AltimeterScale(plane, camera, offset_m, beam, s * t, 0.5);
  ASSERT_TRUE(estimated);
  EXPECT_NEAR(*estimated, s, 1e-12);
  // A grazing beam and a camera below the plane give nothing.
  EXPECT_FALSE(AltimeterScale(plane, camera, offset_m, Eigen::Vector3d::UnitX(), 1.0, 0.5));
  EXPECT_FALSE(AltimeterScale(plane, c_on_plane - plane.n, offset_m, beam, 1.0, 0.5));
}

TEST(MetricWorld, RotationWorldSlamIsRobustToAnOutlier) {
  std::mt19937 rng(2103);
  std::normal_distribution<double> noise(0, 0.5 * kDeg);
  const Eigen::Matrix3d R_true =
      (Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  std::vector<Eigen::Matrix3d> R_slam_cam, R_world_cam;
  for (int k = 0; k < 40; ++k) {
    const Eigen::Matrix3d R_sc =
        Eigen::AngleAxisd(0.1 * k, Eigen::Vector3d::UnitY()).toRotationMatrix();
    Eigen::Matrix3d R_wc = R_true * R_sc;
    R_wc = Eigen::AngleAxisd(noise(rng), Eigen::Vector3d::UnitX()) *
           Eigen::AngleAxisd(noise(rng), Eigen::Vector3d::UnitY()) * R_wc;
    if (k == 7) R_wc = Eigen::AngleAxisd(40 * kDeg, Eigen::Vector3d::UnitX()) * R_wc;  // outlier
    R_slam_cam.push_back(R_sc);
    R_world_cam.push_back(R_wc);
  }
  const auto R = RotationWorldSlam(R_slam_cam, R_world_cam, 5.0);
  ASSERT_TRUE(R);
  EXPECT_LT(Eigen::AngleAxisd(*R * R_true.transpose()).angle() / kDeg, 0.3);
  EXPECT_FALSE(RotationWorldSlam({}, {}, 5.0));
}

TEST(MetricWorld, DepthScaleWithAnOutlierAndItsObservability) {
  std::vector<double> depth, height;
  for (int k = 0; k < 30; ++k) {
    height.push_back(-0.05 * k);                                 // descending, SLAM units
    depth.push_back(4.0 + 1.7 * 0.05 * k + 0.01 * std::sin(k));  // s = 1.7 m per unit
  }
  depth[12] += 2.0;  // a pressure glitch
  const auto fit = DepthScale(depth, height, 0.05);
  ASSERT_TRUE(fit);
  EXPECT_NEAR(fit->s, 1.7, 0.02);
  EXPECT_GT(fit->span_m, 1.7 * 0.05 * 29);
  // A level survey: no vertical motion, no scale.
  EXPECT_FALSE(DepthScale({5, 5.01, 4.99}, {0, 0, 0}, 0.05));
}

TEST(MetricWorld, WithoutSamplesTheManualScaleOrNone) {
  MetricWorldEstimator none({}, Isometry3::Identity());
  EXPECT_EQ(none.Estimate().scale.source, ScaleSource::kNone);
  EXPECT_EQ(none.Estimate().up_source, UpSource::kCamera);
  MetricWorldEstimator manual({}, Isometry3::Identity(), 0.4);
  EXPECT_EQ(manual.Estimate().scale.source, ScaleSource::kManual);
  EXPECT_DOUBLE_EQ(manual.Estimate().scale.metres_per_unit, 0.4);
}

// Our SLAM over a synthetic dive, each keyframe given to an estimator with the simulated
// telemetry at its time; the estimate is compared with the Sim(3) that aligns the SLAM keyframes
// to the true camera centres (the truth of metres per SLAM unit), and with the rotation that
// takes the SLAM keyframes' rotations to the true ones (the truth of gravity in the SLAM frame:
// SLAM's rotations are far more accurate than a position fit's tilt on a level survey).
struct DiveRun {
  double first_keyframe_s = NAN;
  struct Sample {
    double t_s;
    MetricWorld estimate;
  };
  std::vector<Sample> estimates;  // after each keyframe
  double true_scale = 0;
  Eigen::Matrix3d R_world_slam_true;
};

DiveRun RunDive(const std::string& path, uint32_t seed, int frames, bool altimeter, bool attitude) {
  sim::DiveOptions dive;
  dive.path = path;
  dive.world.seabed.seed = seed;
  dive.render_threads = 0;
  sim::DiveSimulator sim(dive);
  sim::SimTelemetryOptions telemetry_options;
  telemetry_options.seed = seed;
  const sim::SimulatedTelemetry telemetry(sim.world(), sim.path(), telemetry_options);
  const auto calib = slam::CalibrationFromCameraModel(sim.camera(), dive.camera.fps);
  slam::SlamOptions slam_options;
  slam_options.sync_mapping = true;
  auto poses = SlamPoses(calib, slam_options, /*ground_input=*/true);
  auto source = SimulatedFrames(&sim, frames);
  MetricWorldEstimator estimator({}, sim.T_body_cam());
  DiveRun run;
  uint32_t map_id = 0;
  std::vector<Eigen::Vector3d> est, gt;
  std::vector<Eigen::Matrix3d> R_slam_cam, R_world_cam_true;
  for (int i = 0; i < frames; ++i) {
    const Frame frame = source->Next().value();
    const PoseResult pose = poses->Pose(frame);
    if (!pose.keyframe || !pose.ground || !pose.T_world_cam) continue;
    if (map_id != 0 && pose.map_id != map_id) break;  // one map is measured
    map_id = pose.map_id;
    if (!std::isfinite(run.first_keyframe_s)) run.first_keyframe_s = frame.t_s;
    MetricKeyframe k;
    k.t_s = frame.t_s;
    k.T_slam_cam = *pose.T_world_cam;
    for (const auto& p : pose.ground->points) k.points_slam.push_back(p.p_world);
    const auto row = telemetry.At(frame.t_s);
    k.depth_m = row.depth_m;
    if (altimeter) k.range_m = row.altitude_m;
    if (attitude && row.rpy_rad) {
      k.q_world_body = Eigen::Quaterniond(telemetry::R_world_body_FromNedEuler(
          (*row.rpy_rad)[0], (*row.rpy_rad)[1], (*row.rpy_rad)[2]));
    }
    estimator.Add(std::move(k));
    run.estimates.push_back({frame.t_s, estimator.Estimate()});
    est.push_back(pose.T_world_cam->translation());
    gt.push_back(frame.truth->T_world_cam.translation());
    R_slam_cam.push_back(pose.T_world_cam->linear());
    R_world_cam_true.push_back(frame.truth->T_world_cam.linear());
  }
  EXPECT_GT(est.size(), 10u) << "SLAM gave too few keyframes";
  if (est.size() >= 3) {
    const auto sim3 = slam::AlignUmeyama(est, gt, /*with_scale=*/true);
    run.true_scale = sim3.scale;
    run.R_world_slam_true = *RotationWorldSlam(R_slam_cam, R_world_cam_true, 5.0);
  }
  return run;
}

double UpErrorDeg(const MetricWorld& w, const Eigen::Matrix3d& R_world_slam_true) {
  const Eigen::Vector3d up_est = w.R_world_slam.transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up_true = R_world_slam_true.transpose() * Eigen::Vector3d::UnitZ();
  return std::acos(std::clamp(up_est.dot(up_true), -1.0, 1.0)) / kDeg;
}

TEST(MetricWorldOnSlam, AltimeterScaleWithin2PercentIn20SecondsAndUpWithin1Degree) {
  const DiveRun run = RunDive("lawnmower", 2101, 30 * 24, true, true);
  ASSERT_FALSE(run.estimates.empty());
  const auto* at_20s = &run.estimates.back();
  for (const auto& e : run.estimates)
    if (e.t_s <= run.first_keyframe_s + 20) at_20s = &e;
  const MetricWorld& w = at_20s->estimate;
  const double error = w.scale.metres_per_unit / run.true_scale - 1;
  double converged_s = NAN;  // the first time the estimate was converged and stayed within 2 %
  for (auto it = run.estimates.rbegin(); it != run.estimates.rend(); ++it) {
    if (!it->estimate.scale.converged ||
        std::abs(it->estimate.scale.metres_per_unit / run.true_scale - 1) > 0.02)
      break;
    converged_s = it->t_s - run.first_keyframe_s;
  }
  std::printf("altimeter: converged within 2 %% %.1f s after the first keyframe\n", converged_s);
  std::printf(
      "altimeter: %d samples, scale %.4f vs true %.4f (%.2f %%), confidence %.2f, up %.3f deg\n",
      w.scale.samples, w.scale.metres_per_unit, run.true_scale, 100 * error, w.scale.confidence,
      UpErrorDeg(w, run.R_world_slam_true));
  EXPECT_EQ(w.scale.source, ScaleSource::kAltimeter) << w.scale.note;
  EXPECT_TRUE(w.scale.converged) << w.scale.note;
  EXPECT_LT(std::abs(error), 0.02);
  EXPECT_EQ(w.up_source, UpSource::kAttitude);
  EXPECT_LT(UpErrorDeg(w, run.R_world_slam_true), 1.0);
}

TEST(MetricWorldOnSlam, DepthAloneWithin5PercentOnTheDivePath) {
  const DiveRun run = RunDive("dive", 2102, 30 * 20, false, true);
  ASSERT_FALSE(run.estimates.empty());
  const MetricWorld& w = run.estimates.back().estimate;
  const double error = w.scale.metres_per_unit / run.true_scale - 1;
  std::printf("depth: %d samples, scale %.4f vs true %.4f (%.2f %%), confidence %.2f, %s\n",
              w.scale.samples, w.scale.metres_per_unit, run.true_scale, 100 * error,
              w.scale.confidence, w.scale.note.c_str());
  EXPECT_EQ(w.scale.source, ScaleSource::kDepth) << w.scale.note;
  EXPECT_LT(std::abs(error), 0.05);
}

TEST(MetricWorldOnSlam, ALevelSurveyWithoutAltimeterSaysTheScaleIsNotObservable) {
  const DiveRun run = RunDive("lawnmower", 2104, 30 * 8, false, false);
  ASSERT_FALSE(run.estimates.empty());
  const MetricWorld& w = run.estimates.back().estimate;
  EXPECT_FALSE(w.scale.converged);
  EXPECT_NE(w.scale.note.find("not observable"), std::string::npos) << w.scale.note;
  // Without attitude, up from the body through the mount: within a few degrees on a level
  // survey (the camera's own -y would be 20° off).
  EXPECT_EQ(w.up_source, UpSource::kBody);
  EXPECT_LT(UpErrorDeg(w, run.R_world_slam_true), 3.0);
}

}  // namespace
}  // namespace egoexo::pipeline
