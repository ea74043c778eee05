#include "egoexo/ground/plane.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "egoexo/common/check.h"

namespace egoexo::ground {

Eigen::Vector3d HorizonLine(const PinholeIntrinsics& K, const Isometry3& T_world_cam,
                            const Eigen::Vector3d& up_world) {
  // l·x = u_w · (R_world_cam K^-1 x): the up component of the pixel's ray.
  Eigen::Matrix3d K_inv;
  K_inv << 1 / K.fx, 0, -K.cx / K.fx, 0, 1 / K.fy, -K.cy / K.fy, 0, 0, 1;
  const Eigen::Vector3d up_cam = T_world_cam.linear().transpose() * up_world;
  const Eigen::Vector3d l = K_inv.transpose() * up_cam;
  const double s = std::hypot(l.x(), l.y());
  return s > 0 ? Eigen::Vector3d(l / s) : l;
}

double ElevationDeg(const Isometry3& T_world_cam, const Eigen::Vector3d& up_world,
                    const Eigen::Vector3d& p_world) {
  const Eigen::Vector3d ray = p_world - T_world_cam.translation();
  const double norm = ray.norm() * up_world.norm();
  if (norm <= 0) return 0;
  return std::asin(std::clamp(ray.dot(up_world) / norm, -1.0, 1.0)) * 180.0 / M_PI;
}

Eigen::Vector3d CameraUpWorld(const Isometry3& T_world_cam) { return -T_world_cam.linear().col(1); }

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = a.normalized().dot(b.normalized());
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

Plane FitPlaneLeastSquares(const std::vector<Eigen::Vector3d>& points_world,
                           const std::vector<int>& indices, const Eigen::Vector3d& up_world) {
  EGOEXO_CHECK(indices.size() >= 3);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : indices) mean += points_world[i];
  mean /= static_cast<double>(indices.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    const Eigen::Vector3d q = points_world[i] - mean;
    scatter += q * q.transpose();
  }
  // Eigenvalues ascend: the first eigenvector is the normal.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Plane plane;
  plane.n = eig.eigenvectors().col(0).normalized();
  if (plane.n.dot(up_world) < 0) plane.n = -plane.n;
  plane.d = -plane.n.dot(mean);
  return plane;
}

namespace {

std::vector<int> Inliers(const std::vector<Eigen::Vector3d>& points, const Plane& plane,
                         double threshold) {
  std::vector<int> inliers;
  for (size_t i = 0; i < points.size(); ++i) {
    if (std::abs(plane.SignedDistance(points[i])) < threshold)
      inliers.push_back(static_cast<int>(i));
  }
  return inliers;
}

}  // namespace

std::optional<PlaneFit> FitGroundPlane(const std::vector<Eigen::Vector3d>& candidates_world,
                                       const Eigen::Vector3d& up_prior_world,
                                       const PlaneOptions& options) {
  const int n = static_cast<int>(candidates_world.size());
  if (n < std::max(3, options.min_inliers)) return std::nullopt;
  const Eigen::Vector3d up = up_prior_world.normalized();
  const double cos_max = std::cos(options.max_normal_angle_deg * M_PI / 180.0);
  const double tau = options.inlier_threshold_u;
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  int best_count = -1;
  Plane best;
  PlaneFit fit;
  for (int it = 0; it < options.max_iterations; ++it) {
    fit.iterations = it + 1;
    const int a = pick(rng), b = pick(rng), c = pick(rng);
    if (a == b || b == c || a == c) continue;
    Eigen::Vector3d normal = (candidates_world[b] - candidates_world[a])
                                 .cross(candidates_world[c] - candidates_world[a]);
    const double len = normal.norm();
    if (len < 1e-12) continue;  // collinear sample
    normal /= len;
    if (normal.dot(up) < 0) normal = -normal;
    if (normal.dot(up) < cos_max) continue;  // the normal prior: walls and ceilings are refused
    const double d = -normal.dot(candidates_world[a]);
    int count = 0;
    for (const Eigen::Vector3d& p : candidates_world) count += std::abs(normal.dot(p) + d) < tau;
    if (count > best_count) {
      best_count = count;
      best = Plane{normal, d};
      if (count >= options.stop_inlier_ratio * n) break;
    }
  }
  if (best_count < options.min_inliers) return std::nullopt;
  // Least-squares refinement on the inliers, recounting (twice: the refined plane can gather a
  // few more points and shed a few).
  Plane plane = best;
  std::vector<int> inliers = Inliers(candidates_world, plane, tau);
  for (int round = 0; round < 2 && inliers.size() >= 3; ++round) {
    const Plane refined = FitPlaneLeastSquares(candidates_world, inliers, up);
    if (refined.n.dot(up) < cos_max) break;  // keep the prior's guarantee
    std::vector<int> next = Inliers(candidates_world, refined, tau);
    if (next.size() < inliers.size()) break;
    plane = refined;
    inliers = std::move(next);
  }
  if (static_cast<int>(inliers.size()) < options.min_inliers) return std::nullopt;
  fit.plane = plane;
  double sum_sq = 0;
  for (int i : inliers) sum_sq += std::pow(plane.SignedDistance(candidates_world[i]), 2);
  fit.rmse_u = std::sqrt(sum_sq / inliers.size());
  fit.inlier_fraction = static_cast<double>(inliers.size()) / n;
  fit.inliers = std::move(inliers);
  return fit;
}

}  // namespace egoexo::ground
