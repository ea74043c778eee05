// ArduSub's attitude in the scene's frames (docs/TELEMETRY.md "Frames"). Pure functions.
//
// ArduSub reports NED/FRD Euler angles (ATTITUDE roll φ, pitch θ, yaw ψ, rad): R_ned_frd =
// Rz(ψ) Ry(θ) Rx(φ). The scene world is ENU-like (z up) and the body FLU (x forward, y left, z
// up): R_world_body = R_enu_ned · R_ned_frd · R_frd_flu.
#pragma once

#include <Eigen/Core>

namespace egoexo::telemetry {

// R_world_body (ENU world, FLU body) from ArduSub's NED/FRD roll, pitch, yaw (rad).
Eigen::Matrix3d R_world_body_FromNedEuler(double roll_rad, double pitch_rad, double yaw_rad);

struct NedEuler {
  double roll_rad = 0, pitch_rad = 0, yaw_rad = 0;
};
// The inverse: ArduSub's angles for a body attitude (pitch in [-90°, 90°], yaw in (-180°, 180°]).
NedEuler NedEulerFromR_world_body(const Eigen::Matrix3d& R_world_body);

}  // namespace egoexo::telemetry
