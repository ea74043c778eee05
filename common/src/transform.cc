#include "egoexo/common/transform.h"

#include <algorithm>
#include <cmath>

#include "egoexo/common/check.h"

namespace egoexo {

Isometry3 LookAt(const Eigen::Vector3d& eye_world, const Eigen::Vector3d& target_world,
                 const Eigen::Vector3d& up_world) {
  const Eigen::Vector3d z_cam = (target_world - eye_world).normalized();  // forward
  Eigen::Vector3d x_cam = z_cam.cross(up_world);                          // right
  EGOEXO_CHECK(x_cam.norm() > 1e-9);
  x_cam.normalize();
  const Eigen::Vector3d y_cam = z_cam.cross(x_cam);  // down, right-handed: x × y = z
  Isometry3 T_world_cam = Isometry3::Identity();
  T_world_cam.linear().col(0) = x_cam;
  T_world_cam.linear().col(1) = y_cam;
  T_world_cam.linear().col(2) = z_cam;
  T_world_cam.translation() = eye_world;
  return T_world_cam;
}

Isometry3 OrbitPose(const OrbitParams& orbit) {
  constexpr double kDegToRad = M_PI / 180.0;
  const double pitch = std::clamp(orbit.pitch_deg, -89.9, 89.9) * kDegToRad;
  const double yaw = orbit.yaw_deg * kDegToRad;
  const Eigen::Vector3d dir_target_to_eye(std::cos(pitch) * std::cos(yaw),
                                          std::cos(pitch) * std::sin(yaw), std::sin(pitch));
  const Eigen::Vector3d eye = orbit.target_world + orbit.distance_m * dir_target_to_eye;
  return LookAt(eye, orbit.target_world, Eigen::Vector3d::UnitZ());
}

bool IsUsablePose(const Isometry3& T, double max_translation_m) {
  if (!T.matrix().allFinite()) return false;
  if (!(T.translation().norm() <= max_translation_m)) return false;
  const Eigen::Matrix3d R = T.linear();
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 &&
         R.determinant() > 0;
}

}  // namespace egoexo
