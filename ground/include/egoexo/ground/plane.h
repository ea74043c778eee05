// Ground candidates and the ground plane of one keyframe (docs/ARCHITECTURE.md "Frames and
// equations"; the paper's "Ground surface estimation"). Pure geometry on Eigen types: no I/O, any
// thread.
//
// Frames: world points `p_world`, camera poses `T_world_cam` (camera to world, OpenCV camera
// axes). Lengths in world units (metres with true poses, SLAM units with SLAM).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "egoexo/common/camera.h"
#include "egoexo/common/transform.h"
#include "egoexo/ground/ground_options.h"

namespace egoexo::ground {

// The plane n·x + d = 0 with unit n pointing up (toward the camera side).
struct Plane {
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  double d = 0;
  double SignedDistance(const Eigen::Vector3d& p_world) const { return n.dot(p_world) + d; }
};

// The orientation-adjusted horizon: the image line l = K^-T R_cam_world u_world
// (docs/ARCHITECTURE.md). A pixel x = (u, v, 1) is on the ground side when l·x < 0 (its ray points
// below the horizontal). Scaled so that (l0, l1) is a unit vector: l·x is then the distance in
// pixels from the line.
Eigen::Vector3d HorizonLine(const PinholeIntrinsics& K, const Isometry3& T_world_cam,
                            const Eigen::Vector3d& up_world);

// Elevation of the ray from the camera centre to p_world above the horizontal plane (degrees;
// negative: below the horizon, on the ground side). The same test as HorizonLine for any lens.
double ElevationDeg(const Isometry3& T_world_cam, const Eigen::Vector3d& up_world,
                    const Eigen::Vector3d& p_world);

// The camera's up direction (camera -y) in the world: the normal prior of the plane fit.
Eigen::Vector3d CameraUpWorld(const Isometry3& T_world_cam);

// The least-squares plane through points[indices] (smallest eigenvector of the scatter), normal
// oriented along `up_world`. Needs at least three non-collinear points.
Plane FitPlaneLeastSquares(const std::vector<Eigen::Vector3d>& points_world,
                           const std::vector<int>& indices, const Eigen::Vector3d& up_world);

struct PlaneFit {
  Plane plane;
  std::vector<int> inliers;    // indices into the candidates: |n·p + d| < tau
  int iterations = 0;          // RANSAC hypotheses drawn
  double inlier_fraction = 0;  // the paper's Eq. 7
  double rmse_u = 0;           // point-to-plane RMS over the inliers (Eq. 8)
};

// RANSAC plane with the normal prior (the paper's Eq. 6): hypotheses whose normal is more than
// `max_normal_angle_deg` from `up_prior_world` are rejected; early stop once
// `stop_inlier_ratio` of the candidates are explained; least-squares refinement on the inliers
// (twice, recounting). Nothing when fewer than `min_inliers` support the best plane.
std::optional<PlaneFit> FitGroundPlane(const std::vector<Eigen::Vector3d>& candidates_world,
                                       const Eigen::Vector3d& up_prior_world,
                                       const PlaneOptions& options);

// Angle between two directions, degrees.
double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

}  // namespace egoexo::ground
