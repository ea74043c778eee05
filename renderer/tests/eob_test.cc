// Documents where the paper's Eq. 1 goes wrong, against docs/ARCHITECTURE.md's P_r = R_r^T (P_w -
// t_r).
#include "egoexo/renderer/eob.h"

#include <gtest/gtest.h>

namespace egoexo {
namespace {

Isometry3 Pose(const Eigen::Vector3d& t, double yaw_deg, double pitch_deg) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(pitch_deg * M_PI / 180, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = t;
  return T;
}

// The correct mapping of a current-camera point into the reference camera.
Eigen::Vector3d Correct(const Isometry3& T_world_cam_r, const Isometry3& T_world_cam_c,
                        const Eigen::Vector3d& p_cam_c) {
  return T_world_cam_r.inverse() * (T_world_cam_c * p_cam_c);
}

TEST(PaperEq1, AgreesOnlyWhenTheReferenceCameraIsUnrotated) {
  const Isometry3 T_world_cam_c = Pose({0.3, -0.1, 2.0}, 12, -5);
  const Eigen::Vector3d p_cam_c(0.1, 0.15, -0.2);  // a point on the ROV, just behind its camera
  // R_r = I: Eq. 1 is exact.
  const Isometry3 T_world_cam_r_unrotated = Pose({0.0, 0.0, 0.0}, 0, 0);
  EXPECT_NEAR((PaperEq1(T_world_cam_r_unrotated, T_world_cam_c, p_cam_c) -
               Correct(T_world_cam_r_unrotated, T_world_cam_c, p_cam_c))
                  .norm(),
              0, 1e-12);
  // A reference camera 20 degrees of yaw away (a turning ROV): Eq. 1 leaves the baseline
  // t_c - t_r in world axes instead of rotating it into the reference camera.
  const Isometry3 T_world_cam_r = Pose({-0.2, 0.0, 0.0}, -20, 3);
  const Eigen::Vector3d eq1 = PaperEq1(T_world_cam_r, T_world_cam_c, p_cam_c);
  const Eigen::Vector3d right = Correct(T_world_cam_r, T_world_cam_c, p_cam_c);
  const Eigen::Vector3d baseline = T_world_cam_c.translation() - T_world_cam_r.translation();
  EXPECT_NEAR((eq1 - right).norm(),
              (baseline - T_world_cam_r.linear().transpose() * baseline).norm(), 1e-12);
  // In pixels, for an 80 degree 640x480 camera, that is tens of pixels.
  CameraModel camera{PinholeIntrinsics::FromHorizontalFov(80, 640, 480), {}};
  const double px_error = (camera.Project(eq1) - camera.Project(right)).norm();
  EXPECT_GT(px_error, 20.0) << "Eq. 1 is off by " << px_error << " px";
}

TEST(ProjectIntoPastFrame, DropsPointsBehindTheReferenceCamera) {
  CameraModel camera{PinholeIntrinsics::FromHorizontalFov(80, 640, 480), {}};
  const Isometry3 T_world_cam_r = Isometry3::Identity();
  Isometry3 T_world_body = Isometry3::Identity();
  T_world_body.translation() = Eigen::Vector3d(0, 0, 2);  // 2 m in front of the camera
  const auto uv =
      ProjectIntoPastFrame(camera, T_world_cam_r, T_world_body, Eigen::Vector3d::Zero());
  ASSERT_TRUE(uv.has_value());
  EXPECT_NEAR((*uv - Eigen::Vector2d(camera.K.cx, camera.K.cy)).norm(), 0, 1e-9);
  T_world_body.translation() = Eigen::Vector3d(0, 0, -2);
  EXPECT_FALSE(ProjectIntoPastFrame(camera, T_world_cam_r, T_world_body, Eigen::Vector3d::Zero()));
}

}  // namespace
}  // namespace egoexo
