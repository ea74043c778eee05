// Rigid transforms and naming (docs/ARCHITECTURE.md "Frames and equations").
//
// `T_a_b` maps points in frame b to frame a: p_a = T_a_b * p_b. Camera frames are OpenCV
// (x right, y down, z forward). The simulated world and the ground frame are z up, metres.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace egoexo {

using Isometry3 = Eigen::Isometry3d;

// Camera pose T_world_cam of a camera at `eye_world` looking at `target_world`, with the image's
// "up" (camera -y) as close as possible to `up_world`. `eye` and `target` must differ, and the
// viewing direction must not be parallel to `up_world` (callers clamp pitch).
Isometry3 LookAt(const Eigen::Vector3d& eye_world, const Eigen::Vector3d& target_world,
                 const Eigen::Vector3d& up_world);

// Yaw (about world z, from world x toward world y), pitch (positive looks down onto the target
// from above) and distance of an orbit camera around `target_world`, in a z-up world.
struct OrbitParams {
  Eigen::Vector3d target_world = Eigen::Vector3d::Zero();
  double yaw_deg = 0.0;     // direction from the target to the eye, about world z
  double pitch_deg = 20.0;  // elevation of the eye above the target's horizontal plane
  double distance_m = 2.0;  // eye to target
};

// T_world_cam of the orbit camera. Pitch is clamped to (-89.9, 89.9) degrees.
Isometry3 OrbitPose(const OrbitParams& orbit);

// A pose a renderer can draw from (any T_a_b): every entry finite, the translation within
// `max_translation_m` of the origin (beyond it a view's eye and target are no longer distinct in
// double precision), and the linear part a rotation (orthonormal within 1e-6, determinant +1).
// For data from outside (recordings, SLAM, telemetry), checked before it reaches LookAt's CHECK.
bool IsUsablePose(const Isometry3& T, double max_translation_m = 1e7);

}  // namespace egoexo
