#include "egoexo/ground/plane.h"

#include <gtest/gtest.h>

#include <random>

#include "test_scene.h"

namespace egoexo::ground {
namespace {

using testing::TestCamera;
using testing::TestIntrinsics;

TEST(Horizon, LineSideAgreesWithTheRayElevation) {
  const PinholeIntrinsics K = TestIntrinsics();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> angle(-35, 35), px(0, 639), py(0, 479);
  int ground_side = 0;
  for (int trial = 0; trial < 50; ++trial) {
    // Rolled and pitched cameras.
    Isometry3 T = TestCamera(0, 0, 1.5, angle(rng));
    T.linear() =
        T.linear() *
        Eigen::AngleAxisd(angle(rng) * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d l = HorizonLine(K, T, Eigen::Vector3d::UnitZ());
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector2d uv(px(rng), py(rng));
      const Eigen::Vector3d p_world = T * (K.Unproject(uv) * 3.0);
      const double side = l.dot(Eigen::Vector3d(uv.x(), uv.y(), 1));
      const double elevation = ElevationDeg(T, Eigen::Vector3d::UnitZ(), p_world);
      if (std::abs(elevation) < 1e-6) continue;
      EXPECT_EQ(side < 0, elevation < 0);
      ground_side += side < 0;
    }
  }
  EXPECT_GT(ground_side, 100);  // both sides were exercised
  EXPECT_LT(ground_side, 900);
}

TEST(Horizon, LevelCameraHasItsHorizonThroughThePrincipalPoint) {
  const PinholeIntrinsics K = TestIntrinsics();
  const Isometry3 T = TestCamera(0, 0, 1.5, 0.0);
  const Eigen::Vector3d l = HorizonLine(K, T, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(l.dot(Eigen::Vector3d(K.cx, K.cy, 1)), 0, 1e-9);
  EXPECT_NEAR(l.dot(Eigen::Vector3d(K.cx, K.cy + 10, 1)), -10, 1e-9);  // below: ground side
}

// Points on the plane n·x + d = 0 in a 4 x 4 square around `centre`'s foot on it.
std::vector<Eigen::Vector3d> PlanePoints(const Eigen::Vector3d& n, double d, int count,
                                         double noise, uint32_t seed,
                                         const Eigen::Vector3d& centre = Eigen::Vector3d::Zero()) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-2, 2);
  std::normal_distribution<double> e(0, noise);
  const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
  std::vector<Eigen::Vector3d> out;
  const Eigen::Vector3d foot = centre - (n.dot(centre) + d) * n;
  for (int i = 0; i < count; ++i) out.push_back(foot + u(rng) * a + u(rng) * b + e(rng) * n);
  return out;
}

TEST(FitGroundPlane, FindsTheFloorAmongOutliersAndALargerWall) {
  const Eigen::Vector3d floor_n = Eigen::Vector3d(0.1, -0.05, 1).normalized();
  auto points = PlanePoints(floor_n, 1.2, 300, 0.01, 1);
  // A wall (vertical plane, rising from 0.2 above the floor) with more points than the floor:
  // the normal prior must refuse it.
  const auto wall =
      PlanePoints(Eigen::Vector3d::UnitX(), -1.0, 400, 0.01, 2, Eigen::Vector3d(1, 0, 1.0));
  points.insert(points.end(), wall.begin(), wall.end());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> box(-3, 3);
  for (int i = 0; i < 100; ++i) points.emplace_back(box(rng), box(rng), box(rng));
  PlaneOptions options;
  const auto fit = FitGroundPlane(points, Eigen::Vector3d::UnitZ(), options);
  ASSERT_TRUE(fit.has_value());
  EXPECT_LT(AngleDeg(fit->plane.n, floor_n), 1.0);
  EXPECT_NEAR(fit->plane.d, 1.2, 0.01);
  EXPECT_GT(fit->plane.n.z(), 0);  // oriented up
  EXPECT_GE(fit->inliers.size(), 300u);
  EXPECT_LT(fit->inliers.size(), 420u);  // not the wall
  EXPECT_LT(fit->rmse_u, 0.05);
  EXPECT_NEAR(fit->inlier_fraction, double(fit->inliers.size()) / points.size(), 1e-12);
}

TEST(FitGroundPlane, RefusesWallsOnlyAndTooFewPoints) {
  PlaneOptions options;
  // A wall: a plane within 60 deg of up slices it in a band 0.2 / sin(30 deg) = 0.4 wide, 10 % of
  // this 4 m wall: 30 points, fewer than the 50 a plane needs.
  EXPECT_FALSE(FitGroundPlane(PlanePoints(Eigen::Vector3d::UnitY(), 1, 300, 0.01, 4),
                              Eigen::Vector3d::UnitZ(), options));
  EXPECT_FALSE(FitGroundPlane(PlanePoints(Eigen::Vector3d::UnitZ(), 1, 40, 0.01, 5),
                              Eigen::Vector3d::UnitZ(), options));  // < 50 inliers
}

TEST(FitGroundPlane, StopsEarlyWhenThePlaneExplainsTheCandidates) {
  PlaneOptions options;
  const auto fit = FitGroundPlane(PlanePoints(Eigen::Vector3d::UnitZ(), 0.5, 500, 0.005, 6),
                                  Eigen::Vector3d::UnitZ(), options);
  ASSERT_TRUE(fit);
  EXPECT_LT(fit->iterations, 50);
  EXPECT_DOUBLE_EQ(fit->inlier_fraction, 1.0);
}

TEST(FitPlaneLeastSquares, IsExactOnExactPoints) {
  const Eigen::Vector3d n = Eigen::Vector3d(-0.2, 0.3, 1).normalized();
  const auto pts = PlanePoints(n, -0.7, 20, 0.0, 7);
  std::vector<int> all(pts.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const Plane p = FitPlaneLeastSquares(pts, all, Eigen::Vector3d::UnitZ());
  EXPECT_LT(AngleDeg(p.n, n), 1e-6);
  EXPECT_NEAR(p.d, -0.7, 1e-9);
}

}  // namespace
}  // namespace egoexo::ground
