// Pure multi-view geometry for the SLAM (no I/O, no map): triangulation, the pose-only
// optimisation used by tracking, and the homography / fundamental-matrix two-view
// initialisation of ORB-SLAM (Mur-Artal et al., T-RO 2015, section IV). Pixels are undistorted
// pixels of the pinhole K; poses are T_cam_world. Any thread may call these.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "egoexo/common/camera.h"
#include "egoexo/common/transform.h"

namespace egoexo::slam::internal {

// Linear (DLT) triangulation of one point seen at undistorted pixels uv1, uv2 by cameras with
// T_cam_world poses T1, T2. Returns p_world (homogeneous w ~ 0 gives nullopt).
std::optional<Eigen::Vector3d> Triangulate(const PinholeIntrinsics& K,
                                           const Isometry3& T1_cam_world,
                                           const Isometry3& T2_cam_world,
                                           const Eigen::Vector2d& uv1, const Eigen::Vector2d& uv2);

// One 2-D/3-D correspondence for pose-only optimisation.
struct PoseObservation {
  Eigen::Vector3d p_world;
  Eigen::Vector2d uv;       // undistorted pixel
  double inv_sigma2 = 1.0;  // 1 / (pyramid scale)², the keypoint's information
};

struct PoseOptimizationOptions {
  double chi2_threshold = 5.991;  // 2 DoF at 95 %: outliers re-classified each round (ORB-SLAM)
  int rounds = 4;
  int iterations_per_round = 10;
  double huber_delta = 2.447;  // sqrt(5.991), in whitened pixels
};

// Gauss-Newton on SE(3) (left perturbation, translation first) with a Huber loss; in each round
// observations with chi² above the threshold are marked outliers and left out of the next.
// `outlier` (resized to the observations) is the final classification. Returns the number of
// inliers and refines `T_cam_world` in place.
int OptimizePose(const PinholeIntrinsics& K, const std::vector<PoseObservation>& observations,
                 const PoseOptimizationOptions& options, Isometry3* T_cam_world,
                 std::vector<bool>* outlier);

// Reprojection residual r = project(T p) - uv and its 2x6 Jacobian with respect to a left
// perturbation exp([rho; phi]) of T_cam_world (exposed for the numerical Jacobian test).
// Returns false when the point is behind the camera.
bool PoseResidual(const PinholeIntrinsics& K, const Isometry3& T_cam_world,
                  const Eigen::Vector3d& p_world, const Eigen::Vector2d& uv, Eigen::Vector2d* r,
                  Eigen::Matrix<double, 2, 6>* J);

// SE(3) exponential of xi = [rho; phi] (translation, rotation vector).
Isometry3 ExpSE3(const Eigen::Matrix<double, 6, 1>& xi);
// Its inverse for rotations of less than pi: LogSE3(ExpSE3(xi)) = xi.
Eigen::Matrix<double, 6, 1> LogSE3(const Isometry3& T);
// The motion T carried on at the same twist for `ratio` times as long: exp(ratio log T), so that
// ScaleMotion(T, 2) = T T (a camera's velocity T_cam_world(k) T_cam_world(k-1)^-1 over another
// frame interval).
Isometry3 ScaleMotion(const Isometry3& T, double ratio);

// The isometry [R | t] of OpenCV's rotation (3x3, or a 3-vector in Rodrigues form) and
// translation (3x1), as solvePnP and the H/E decompositions give them.
Isometry3 IsometryFromCv(const cv::Mat& rotation, const cv::Mat& translation);

// K as OpenCV's camera matrix (pixels), for its two-view and PnP solvers.
cv::Matx33d CameraMatrix(const PinholeIntrinsics& K);

struct TwoViewOptions {
  double sigma_px = 1.0;            // keypoint noise at level 0
  double h_ratio_threshold = 0.45;  // take H when S_H / (S_H + S_F) is above (docs/ARCHITECTURE.md)
  double min_parallax_deg = 1.0;    // median parallax the map must have
  // Median image motion left after the best pure rotation, in sigmas: below it the camera
  // only rotated or stood still, whatever a candidate claims.
  double min_translation_parallax_px = 3.0;
  int min_triangulated = 50;       // good points the map must have
  double min_good_fraction = 0.9;  // good points / inliers of the chosen model
  double ambiguity_ratio = 0.75;   // second-best solution must have fewer good points than this
  int ransac_iterations = 200;
};

struct TwoViewResult {
  Isometry3 T_cam2_cam1 = Isometry3::Identity();  // second camera pose (first at the origin)
  std::vector<Eigen::Vector3d> p_cam1;            // triangulated points in camera 1
  std::vector<bool> triangulated;                 // per match
  bool used_homography = false;
  double score_ratio_h = 0;
  double median_parallax_deg = 0;
  int good = 0;
};

// Two-view reconstruction from matched undistorted pixels. nullopt when the motion is not
// recoverable (too little parallax, ambiguous, too few good points): the caller keeps waiting
// for a better pair instead of initialising a garbage map.
std::optional<TwoViewResult> ReconstructTwoView(const PinholeIntrinsics& K,
                                                const std::vector<Eigen::Vector2d>& uv1,
                                                const std::vector<Eigen::Vector2d>& uv2,
                                                const TwoViewOptions& options,
                                                const char** why_not = nullptr);

}  // namespace egoexo::slam::internal
