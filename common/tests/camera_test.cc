#include "egoexo/common/camera.h"

#include <gtest/gtest.h>

#include <cmath>

#include "egoexo/common/transform.h"

namespace egoexo {
namespace {

TEST(PinholeIntrinsics, VerticalFovMapsImageEdgesToHalfAngle) {
  const auto K = PinholeIntrinsics::FromVerticalFov(60.0, 640, 480);
  EXPECT_DOUBLE_EQ(K.cx, 319.5);
  EXPECT_DOUBLE_EQ(K.cy, 239.5);
  // A ray 30 degrees below the axis lands on the bottom edge of the image (v = height - 0.5).
  const Eigen::Vector3d p_cam(0, std::tan(30.0 * M_PI / 180.0), 1);
  EXPECT_NEAR(K.Project(p_cam).y(), 479.5, 1e-9);
}

TEST(PinholeIntrinsics, HorizontalFovMapsImageEdgesToHalfAngle) {
  const auto K = PinholeIntrinsics::FromHorizontalFov(80.0, 640, 480);
  const Eigen::Vector3d p_cam(std::tan(40.0 * M_PI / 180.0), 0, 1);
  EXPECT_NEAR(K.Project(p_cam).x(), 639.5, 1e-9);
  EXPECT_DOUBLE_EQ(K.fx, K.fy);
}

TEST(PinholeIntrinsics, UnprojectInvertsProject) {
  const auto K = PinholeIntrinsics::FromVerticalFov(45.0, 1280, 720);
  const Eigen::Vector3d p_cam(0.3, -0.2, 2.5);
  const Eigen::Vector3d ray = K.Unproject(K.Project(p_cam));
  EXPECT_NEAR((ray * p_cam.z() - p_cam).norm(), 0, 1e-12);
}

TEST(LookAt, OpticalAxisPointsAtTargetAndImageUpIsWorldUp) {
  const Eigen::Vector3d eye(1, 2, 3), target(4, -1, 2);
  const Isometry3 T_world_cam = LookAt(eye, target, Eigen::Vector3d::UnitZ());
  // The target is on the optical axis: p_cam = (0, 0, |target - eye|).
  const Eigen::Vector3d p_cam = T_world_cam.inverse() * target;
  EXPECT_NEAR(p_cam.x(), 0, 1e-12);
  EXPECT_NEAR(p_cam.y(), 0, 1e-12);
  EXPECT_NEAR(p_cam.z(), (target - eye).norm(), 1e-12);
  // A point above the target appears above the image centre (smaller v, i.e. camera y < 0).
  const Eigen::Vector3d above = T_world_cam.inverse() * (target + Eigen::Vector3d::UnitZ());
  EXPECT_LT(above.y(), 0);
  // The rotation is proper (right-handed).
  EXPECT_NEAR(T_world_cam.linear().determinant(), 1.0, 1e-12);
}

TEST(OrbitPose, YawPitchDistancePlaceTheEye) {
  OrbitParams orbit;
  orbit.target_world = Eigen::Vector3d(1, 1, 0);
  orbit.yaw_deg = 90;
  orbit.pitch_deg = 30;
  orbit.distance_m = 2;
  const Isometry3 T_world_cam = OrbitPose(orbit);
  const Eigen::Vector3d eye = T_world_cam.translation();
  EXPECT_NEAR((eye - orbit.target_world).norm(), 2.0, 1e-12);
  EXPECT_NEAR(eye.x(), 1.0, 1e-12);  // yaw 90: the eye is on +y of the target
  EXPECT_NEAR(eye.y(), 1.0 + 2 * std::cos(M_PI / 6), 1e-12);
  EXPECT_NEAR(eye.z(), 2 * std::sin(M_PI / 6), 1e-12);
  // Looking at the target.
  EXPECT_NEAR((T_world_cam.inverse() * orbit.target_world).head<2>().norm(), 0, 1e-12);
}

TEST(OrbitPose, PitchIsClampedAwayFromThePole) {
  OrbitParams orbit;
  orbit.pitch_deg = 90;  // straight down would make the image axes undefined
  const Isometry3 T_world_cam = OrbitPose(orbit);
  EXPECT_TRUE(T_world_cam.matrix().allFinite());
  EXPECT_GT(T_world_cam.translation().z(), 0);
}

}  // namespace
}  // namespace egoexo

namespace egoexo {
namespace {

TEST(IsUsablePose, RefusesNonFiniteFarAndNonRotationPoses) {
  Isometry3 T = OrbitPose(OrbitParams{});
  EXPECT_TRUE(IsUsablePose(T));
  Isometry3 nan = T;
  nan.translation().x() = NAN;
  EXPECT_FALSE(IsUsablePose(nan));
  Isometry3 far = T;
  far.translation().z() = 1e300;  // finite, but no view can be placed there
  EXPECT_FALSE(IsUsablePose(far));
  Isometry3 scaled = T;
  scaled.linear() *= 2;
  EXPECT_FALSE(IsUsablePose(scaled));
  Isometry3 mirrored = T;
  mirrored.linear().col(0) *= -1;
  EXPECT_FALSE(IsUsablePose(mirrored));
  Isometry3 inf_rotation = T;
  inf_rotation.linear()(1, 1) = INFINITY;
  EXPECT_FALSE(IsUsablePose(inf_rotation));
}

TEST(RadTanDistortion, UndistortInvertsDistortAcrossTheImage) {
  // Strong barrel distortion like the SUBVO pool camera.
  RadTanDistortion d{-0.35, 0.12, 0.001, -0.0005, -0.02};
  for (double x = -0.6; x <= 0.6; x += 0.1) {
    for (double y = -0.45; y <= 0.45; y += 0.1) {
      const Eigen::Vector2d xy(x, y);
      EXPECT_NEAR((d.Undistort(d.Distort(xy)) - xy).norm(), 0, 1e-10) << x << " " << y;
    }
  }
}

TEST(CameraModel, ProjectMatchesOpenCvConventionAndUnprojectInvertsIt) {
  CameraModel cam;
  cam.K = PinholeIntrinsics::FromHorizontalFov(80, 640, 480);
  cam.distortion = {-0.2, 0.05, 0, 0, 0};
  const Eigen::Vector3d p_cam(0.4, -0.3, 2.0);
  const Eigen::Vector2d uv = cam.Project(p_cam);
  // By hand: x = 0.2, y = -0.15, r² = 0.0625, radial = 1 - 0.0125 + 0.05 * 0.00390625.
  const double radial = 1 - 0.2 * 0.0625 + 0.05 * 0.0625 * 0.0625;
  EXPECT_NEAR(uv.x(), cam.K.fx * 0.2 * radial + cam.K.cx, 1e-9);
  EXPECT_NEAR(uv.y(), cam.K.fy * -0.15 * radial + cam.K.cy, 1e-9);
  EXPECT_NEAR((cam.Unproject(uv) * p_cam.z() - p_cam).norm(), 0, 1e-9);
}

}  // namespace
}  // namespace egoexo
