#include "egoexo/slam/evaluation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "egoexo/common/error.h"

namespace egoexo::slam {
namespace {

// A wandering trajectory at 10 Hz with varied orientations (a deterministic seed).
std::vector<StampedPose> RandomTrajectory(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> step(0, 0.3);
  std::vector<StampedPose> poses(n);
  Eigen::Vector3d p(0, 0, 0);
  for (int i = 0; i < n; ++i) {
    poses[i].t_s = 100.0 + 0.1 * i;
    p += Eigen::Vector3d(0.5 + step(rng), step(rng), 0.5 * step(rng));
    poses[i].T_world_cam.translation() = p;
    poses[i].T_world_cam.linear() =
        Eigen::AngleAxisd(0.2 * i + step(rng),
                          Eigen::Vector3d(step(rng), step(rng), 1).normalized())
            .toRotationMatrix();
  }
  return poses;
}

// The estimate a monocular SLAM would give: gt = s R est + t, i.e. est = (gt - t) / s in a
// rotated frame; orientations rotated by R^T too.
std::vector<StampedPose> Transformed(const std::vector<StampedPose>& gt, const Sim3& gt_from_est) {
  std::vector<StampedPose> est = gt;
  for (auto& pose : est) {
    pose.T_world_cam.translation() = gt_from_est.R.transpose() *
                                     (pose.T_world_cam.translation() - gt_from_est.t) /
                                     gt_from_est.scale;
    pose.T_world_cam.linear() = gt_from_est.R.transpose() * pose.T_world_cam.linear();
  }
  return est;
}

Sim3 KnownSim3() {
  Sim3 sim;
  sim.scale = 3.7;
  sim.R = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  sim.t = Eigen::Vector3d(4, -2, 0.5);
  return sim;
}

TEST(Evaluation, UmeyamaRecoversAKnownSim3) {
  const auto gt = RandomTrajectory(50, 1);
  const Sim3 truth = KnownSim3();
  const auto est = Transformed(gt, truth);
  std::vector<Eigen::Vector3d> p_gt, p_est;
  for (size_t i = 0; i < gt.size(); ++i) {
    p_gt.push_back(gt[i].T_world_cam.translation());
    p_est.push_back(est[i].T_world_cam.translation());
  }
  const Sim3 sim = AlignUmeyama(p_est, p_gt, true);
  EXPECT_NEAR(sim.scale, truth.scale, 1e-9);
  EXPECT_LT((sim.R - truth.R).norm(), 1e-9);
  EXPECT_LT((sim.t - truth.t).norm(), 1e-9);
  EXPECT_NEAR(sim.R.determinant(), 1.0, 1e-12);

  const AteResult ate = ComputeAte(gt, est);
  EXPECT_EQ(ate.matched, 50u);
  EXPECT_EQ(ate.estimated, 50u);
  EXPECT_EQ(ate.ground_truth, 50u);
  EXPECT_LT(ate.rmse_m, 1e-9);
  EXPECT_LT(ate.max_m, 1e-9);
  EXPECT_NEAR(ate.alignment.scale, truth.scale, 1e-9);
  double path = 0;
  for (size_t i = 1; i < gt.size(); ++i) path += (p_gt[i] - p_gt[i - 1]).norm();
  EXPECT_NEAR(ate.gt_path_length_m, path, 1e-9);
  EXPECT_LT(ate.rmse_percent_of_path(), 1e-9);

  const RpeResult rpe = ComputeRpe(gt, est, 0.02, 1);
  EXPECT_EQ(rpe.pairs, 49u);
  EXPECT_LT(rpe.trans_rmse_m, 1e-9);
  EXPECT_LT(rpe.rot_rmse_deg, 1e-6);
  EXPECT_NEAR(rpe.scale, truth.scale, 1e-9);
}

TEST(Evaluation, Se3AlignmentLeavesTheScaleError) {
  const auto gt = RandomTrajectory(30, 2);
  Sim3 truth = KnownSim3();
  const auto est = Transformed(gt, truth);
  const AteResult ate = ComputeAte(gt, est, 0.02, /*with_scale=*/false);
  EXPECT_EQ(ate.alignment.scale, 1.0);
  EXPECT_GT(ate.rmse_m, 0.1);
  // Without a scale error, SE(3) recovers the rigid motion exactly.
  truth.scale = 1;
  const AteResult rigid = ComputeAte(gt, Transformed(gt, truth), 0.02, false);
  EXPECT_LT(rigid.rmse_m, 1e-9);
  EXPECT_LT((rigid.alignment.R - truth.R).norm(), 1e-9);
}

TEST(Evaluation, UmeyamaNeverReturnsAReflection) {
  // Points mirrored through a plane: the best orthogonal fit is a reflection; R must stay a
  // rotation.
  std::vector<Eigen::Vector3d> est, gt;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    est.push_back(p);
    gt.push_back(Eigen::Vector3d(p.x(), p.y(), -p.z()));
  }
  const Sim3 sim = AlignUmeyama(est, gt, true);
  EXPECT_NEAR(sim.R.determinant(), 1.0, 1e-12);
  EXPECT_LT((sim.R * sim.R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(Evaluation, NoiseGivesTheExpectedRmse) {
  const auto gt = RandomTrajectory(4000, 4);
  auto est = Transformed(gt, KnownSim3());
  // Isotropic noise of sigma per axis in gt units: the 3-D error RMSE is sigma sqrt(3) (the
  // alignment absorbs a negligible part of it with 4000 poses).
  const double sigma_m = 0.05;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, sigma_m / KnownSim3().scale);
  for (auto& pose : est) {
    pose.T_world_cam.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  }
  const AteResult ate = ComputeAte(gt, est);
  EXPECT_NEAR(ate.rmse_m, sigma_m * std::sqrt(3.0), 0.05 * sigma_m * std::sqrt(3.0));
  EXPECT_NEAR(ate.alignment.scale, KnownSim3().scale, 1e-3);
  EXPECT_LE(ate.median_m, ate.max_m);
  EXPECT_LE(ate.mean_m, ate.rmse_m);
  // Consecutive relative translations differ by two independent noises: sigma sqrt(6).
  const RpeResult rpe = ComputeRpe(gt, est, 0.02, 1);
  EXPECT_NEAR(rpe.trans_rmse_m, sigma_m * std::sqrt(6.0), 0.05 * sigma_m * std::sqrt(6.0));
  EXPECT_LT(rpe.rot_rmse_deg, 1e-6);  // orientations are untouched
}

TEST(Evaluation, AssociatesByTimeWithOffsetsOneToOne) {
  const auto gt = RandomTrajectory(10, 6);  // t = 100.0, 100.1, ..., 100.9
  std::vector<StampedPose> est;
  for (double t : {99.5, 100.005, 100.095, 100.11, 100.33, 100.4, 100.49, 100.7, 101.5}) {
    StampedPose p;
    p.t_s = t;
    est.push_back(p);
  }
  const auto pairs = AssociateByTime(gt, est, 0.02);
  // 100.095 and 100.11 both want gt 100.1: the closer (100.095) wins, 100.11 stays unmatched.
  // 100.49 is 0.01 from 100.5; 99.5, 100.33 and 101.5 are too far.
  const std::vector<std::pair<size_t, size_t>> expected = {{0, 1}, {1, 2}, {4, 5}, {5, 6}, {7, 7}};
  EXPECT_EQ(pairs, expected);
  const std::vector<std::pair<size_t, size_t>> exact = {{4, 5}, {7, 7}};
  EXPECT_EQ(AssociateByTime(gt, est, 0.001), exact);  // 100.4 and 100.7 are on the gt times
}

TEST(Evaluation, MatchesAnEstimateWithATimeOffset) {
  const auto gt = RandomTrajectory(40, 7);
  auto est = Transformed(gt, KnownSim3());
  for (auto& pose : est) pose.t_s += 0.013;
  EXPECT_EQ(ComputeAte(gt, est, 0.02).matched, 40u);
  EXPECT_LT(ComputeAte(gt, est, 0.02).rmse_m, 1e-9);
  EXPECT_THROW(ComputeAte(gt, est, 0.01), InputError);  // nothing within 10 ms
}

TEST(Evaluation, TooFewMatchesThrow) {
  const auto gt = RandomTrajectory(10, 8);
  std::vector<StampedPose> est(gt.begin(), gt.begin() + 2);
  EXPECT_THROW(ComputeAte(gt, est), InputError);
  EXPECT_THROW(ComputeRpe(gt, est, 0.02, 1), InputError);
  try {
    ComputeAte(gt, est);
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("only 2"), std::string::npos) << e.what();
  }
  const auto three = std::vector<StampedPose>(gt.begin(), gt.begin() + 3);
  EXPECT_NO_THROW(ComputeAte(gt, three));
  EXPECT_THROW(ComputeRpe(gt, three, 0.02, 3), InputError);  // no pair 3 apart
  EXPECT_THROW(ComputeRpe(gt, three, 0.02, 0), InputError);
}

TEST(Evaluation, PositionOnlyGroundTruthGivesNanRotation) {
  auto gt = RandomTrajectory(20, 9);
  const auto est = Transformed(gt, KnownSim3());
  for (auto& pose : gt) pose.T_world_cam.linear().setIdentity();  // placeholder orientations
  const RpeResult rpe = ComputeRpe(gt, est, 0.02, 2);
  EXPECT_EQ(rpe.pairs, 18u);
  EXPECT_TRUE(std::isnan(rpe.rot_rmse_deg));
  EXPECT_LT(rpe.trans_rmse_m, 1e-9);  // world displacements still agree after the alignment
}

// Ground truth with a 5 s gap; the estimate of each stretch in its own similarity frame (two
// maps, or truth that is wrong across the gap): one alignment over both fails, one per stretch
// recovers each exactly. A third stretch too short to count is left out.
TEST(Evaluation, StretchesBetweenGapsAreAlignedOnTheirOwn) {
  auto gt = RandomTrajectory(60, 10);
  for (int i = 30; i < 60; ++i) gt[i].t_s += 5.0;  // a gap between 30 and 31
  for (int i = 57; i < 60; ++i) gt[i].t_s += 5.0;  // and a stretch of 3 poses at the end
  std::vector<StampedPose> first(gt.begin(), gt.begin() + 30), second(gt.begin() + 30, gt.end());
  Sim3 other = KnownSim3();
  other.scale = 0.4;
  first = Transformed(first, KnownSim3());
  second = Transformed(second, other);
  std::vector<StampedPose> est = first;
  est.insert(est.end(), second.begin(), second.end());

  EXPECT_GT(ComputeAte(gt, est).rmse_m, 0.1);  // one alignment cannot fit both
  const std::vector<StretchAte> stretches = ComputeAteByStretch(gt, est, 1.0, 10);
  ASSERT_EQ(stretches.size(), 2u);
  EXPECT_DOUBLE_EQ(stretches[0].t_begin_s, gt[0].t_s);
  EXPECT_DOUBLE_EQ(stretches[0].t_end_s, gt[29].t_s);
  EXPECT_EQ(stretches[0].ate.matched, 30u);
  EXPECT_EQ(stretches[1].ate.matched, 27u);
  EXPECT_NEAR(stretches[0].ate.alignment.scale, 3.7, 1e-9);
  EXPECT_NEAR(stretches[1].ate.alignment.scale, 0.4, 1e-9);
  for (const auto& s : stretches) EXPECT_LT(s.ate.rmse_m, 1e-9);
  EXPECT_EQ(ComputeAteByStretch(gt, est, 1.0, 3).size(), 3u);     // the short one counts now
  EXPECT_EQ(ComputeAteByStretch(gt, est, 10.0, 10).size(), 1u);   // no cut: one stretch
  EXPECT_TRUE(ComputeAteByStretch(gt, first, 1.0, 40).empty());   // none with 40 poses
  EXPECT_EQ(ComputeAteByStretch(gt, first, 1.0, 10).size(), 1u);  // an estimate of one stretch
  EXPECT_THROW(ComputeAteByStretch(gt, est, 0.0, 10), InputError);
  EXPECT_THROW(ComputeAteByStretch(gt, est, 0.03, 10), InputError);  // not > 2 x 0.02 s
  EXPECT_THROW(ComputeAteByStretch(gt, est, 1.0, 2), InputError);
  EXPECT_TRUE(ComputeAteByStretch(gt, {}, 1.0, 10).empty());
  // Estimated poses just beyond a stretch's ends, within the association window, count once.
  std::vector<StampedPose> shifted = est;
  for (auto& pose : shifted) pose.t_s += 0.015;
  const auto near = ComputeAteByStretch(gt, shifted, 1.0, 10);
  ASSERT_EQ(near.size(), 2u);
  EXPECT_EQ(near[0].ate.matched + near[1].ate.matched, 57u);
}

}  // namespace
}  // namespace egoexo::slam
