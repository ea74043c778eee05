#include "egoexo/telemetry/attitude.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace egoexo::telemetry {
namespace {

// ENU from NED: swap x and y, negate z. FRD from FLU: negate y and z. Both are their own inverse.
Eigen::Matrix3d R_enu_ned() {
  Eigen::Matrix3d R;
  R << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  return R;
}
Eigen::Matrix3d R_frd_flu() { return Eigen::Vector3d(1, -1, -1).asDiagonal(); }

}  // namespace

Eigen::Matrix3d R_world_body_FromNedEuler(double roll_rad, double pitch_rad, double yaw_rad) {
  const Eigen::Matrix3d R_ned_frd = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                                     Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) *
                                     Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
                                        .toRotationMatrix();
  return R_enu_ned() * R_ned_frd * R_frd_flu();
}

NedEuler NedEulerFromR_world_body(const Eigen::Matrix3d& R_world_body) {
  const Eigen::Matrix3d R = R_enu_ned() * R_world_body * R_frd_flu();  // R_ned_frd
  // R = Rz(ψ) Ry(θ) Rx(φ): R(2,0) = -sin θ, R(2,1) = cos θ sin φ, R(2,2) = cos θ cos φ,
  // R(1,0) = cos θ sin ψ, R(0,0) = cos θ cos ψ.
  NedEuler e;
  e.pitch_rad = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  e.roll_rad = std::atan2(R(2, 1), R(2, 2));
  e.yaw_rad = std::atan2(R(1, 0), R(0, 0));
  return e;
}

}  // namespace egoexo::telemetry
