#include "egoexo/ground/patch.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>

namespace egoexo::ground {
namespace {

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Points (u, v, h) without those whose h departs from their neighbours' median by more than
// `outlier_mads` robust standard deviations (PatchOptions).
std::vector<Eigen::Vector3d> DropHeightOutliers(const std::vector<Eigen::Vector3d>& local,
                                                const PatchOptions& options) {
  const size_t n = local.size();
  const size_t k = std::min<size_t>(options.outlier_neighbours, n > 0 ? n - 1 : 0);
  if (k < 2) return local;
  std::vector<double> residual(n);
  std::vector<std::pair<double, size_t>> by_distance(n);
  std::vector<double> heights;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j)
      by_distance[j] = {(local[j].head<2>() - local[i].head<2>()).squaredNorm(), j};
    // The k nearest others (index 0 after sorting is the point itself).
    std::partial_sort(by_distance.begin(), by_distance.begin() + k + 1, by_distance.end());
    heights.clear();
    for (size_t m = 1; m <= k; ++m) heights.push_back(local[by_distance[m].second].z());
    residual[i] = local[i].z() - Median(heights);
  }
  std::vector<double> abs_residual(n);
  for (size_t i = 0; i < n; ++i) abs_residual[i] = std::abs(residual[i]);
  const double sigma = 1.4826 * Median(abs_residual);
  if (!(sigma > 0)) return local;
  std::vector<Eigen::Vector3d> kept;
  kept.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    if (std::abs(residual[i]) <= options.outlier_mads * sigma) kept.push_back(local[i]);
  }
  return kept;
}

}  // namespace

std::optional<GroundPatch> BuildPatch(const Plane& plane, const Isometry3& T_world_cam,
                                      const std::vector<Eigen::Vector3d>& ground_points_world,
                                      const ProjectFn& project, const ImageSize& image,
                                      const PatchOptions& options) {
  if (ground_points_world.size() < 3) return std::nullopt;
  GroundPatch patch;
  const Eigen::Vector3d c = T_world_cam.translation();
  patch.n = plane.n;
  patch.x0_world = c - plane.SignedDistance(c) * plane.n;  // closest point of the plane to c
  // e_u: the camera's optical axis projected onto the plane (or its x axis when looking down).
  Eigen::Vector3d forward = T_world_cam.linear().col(2);
  forward -= forward.dot(plane.n) * plane.n;
  if (forward.norm() < 1e-6)
    forward = T_world_cam.linear().col(0) - plane.n * plane.n.dot(T_world_cam.linear().col(0));
  patch.e_u = forward.normalized();
  patch.e_v = plane.n.cross(patch.e_u);

  // Eq. 3: local coordinates (u, v, h) of every point.
  std::vector<Eigen::Vector3d> local;
  local.reserve(ground_points_world.size());
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  const double altitude = plane.SignedDistance(c);
  double max_range = options.max_range_altitudes * altitude;
  if (options.max_range_u > 0)
    max_range = max_range > 0 ? std::min(max_range, options.max_range_u) : options.max_range_u;
  for (const Eigen::Vector3d& p : ground_points_world) {
    const Eigen::Vector3d q = p - patch.x0_world;
    if (max_range > 0 && (q - q.dot(plane.n) * plane.n).norm() > max_range) continue;
    local.emplace_back(q.dot(patch.e_u), q.dot(patch.e_v), q.dot(plane.n));
    lo = lo.cwiseMin(local.back().head<2>());
    hi = hi.cwiseMax(local.back().head<2>());
  }
  if (options.outlier_mads > 0) local = DropHeightOutliers(local, options);
  if (local.size() < 3) return std::nullopt;
  lo = Eigen::Vector2d(1e300, 1e300);
  hi = -lo;
  for (const Eigen::Vector3d& q : local) {
    lo = lo.cwiseMin(q.head<2>());
    hi = hi.cwiseMax(q.head<2>());
  }
  const Eigen::Vector2d extent = hi - lo;
  if (extent.minCoeff() <= 0) return std::nullopt;
  // The cap: two triangles per grid cell over the bounding box, at most max_triangles.
  patch.cell_u = std::max(options.cell_u,
                          std::sqrt(2.0 * extent.x() * extent.y() / options.max_triangles) * 1.001);
  patch.u0 = lo.x();
  patch.v0 = lo.y();
  patch.cols = static_cast<int>(std::floor(extent.x() / patch.cell_u)) + 1;
  patch.rows = static_cast<int>(std::floor(extent.y() / patch.cell_u)) + 1;
  if (patch.cols < 2 || patch.rows < 2) return std::nullopt;
  const size_t nv = static_cast<size_t>(patch.cols) * patch.rows;
  patch.h.assign(nv, 0.0f);
  std::vector<uint8_t> in_hull(nv, 0);

  // Delaunay triangulation of the (u, v) samples; its triangles cover exactly their convex hull,
  // so rasterising them over the grid both interpolates linearly (LinearNDInterpolator) and marks
  // the hull. Vertices outside the hull would get the nearest sample's height in the paper, but
  // every triangle touching one is dropped, so they are only marked invalid here.
  const float margin = 1.0f;
  cv::Subdiv2D subdiv(cv::Rect2f(
      static_cast<float>(lo.x()) - margin, static_cast<float>(lo.y()) - margin,
      static_cast<float>(extent.x()) + 2 * margin, static_cast<float>(extent.y()) + 2 * margin));
  std::map<std::pair<float, float>, float> height_of;
  for (const Eigen::Vector3d& q : local) {
    const cv::Point2f pt(static_cast<float>(q.x()), static_cast<float>(q.y()));
    const auto [it, is_new] =
        height_of.emplace(std::make_pair(pt.x, pt.y), static_cast<float>(q.z()));
    if (!is_new) continue;
    // OpenCV's point location walks the triangulation in float and can fail on real SLAM
    // samples (PTLOC_ERROR, thrown before the triangulation is changed; a cave keyframe's 409
    // samples, ground/tests/data/subdiv_locate_failure.txt): that sample is left out rather
    // than the whole keyframe lost (the server's worker skipped it) or egoexo-ground ended.
    try {
      subdiv.insert(pt);
    } catch (const cv::Exception&) {
      height_of.erase(it);
    }
  }
  std::vector<cv::Vec6f> tris;
  subdiv.getTriangleList(tris);
  for (const cv::Vec6f& t : tris) {
    Eigen::Vector2d p[3];
    float hv[3];
    bool real = true;
    for (int k = 0; k < 3; ++k) {
      const auto it = height_of.find({t[2 * k], t[2 * k + 1]});
      if (it == height_of.end()) {  // a corner of Subdiv2D's outer virtual triangle
        real = false;
        break;
      }
      p[k] = Eigen::Vector2d(t[2 * k], t[2 * k + 1]);
      hv[k] = it->second;
    }
    if (!real) continue;
    const double det =
        (p[1] - p[0]).x() * (p[2] - p[0]).y() - (p[1] - p[0]).y() * (p[2] - p[0]).x();
    if (std::abs(det) < 1e-18) continue;
    const Eigen::Vector2d bmin = p[0].cwiseMin(p[1]).cwiseMin(p[2]);
    const Eigen::Vector2d bmax = p[0].cwiseMax(p[1]).cwiseMax(p[2]);
    const int i0 = std::max(0, static_cast<int>(std::ceil((bmin.x() - patch.u0) / patch.cell_u)));
    const int i1 = std::min(patch.cols - 1,
                            static_cast<int>(std::floor((bmax.x() - patch.u0) / patch.cell_u)));
    const int j0 = std::max(0, static_cast<int>(std::ceil((bmin.y() - patch.v0) / patch.cell_u)));
    const int j1 = std::min(patch.rows - 1,
                            static_cast<int>(std::floor((bmax.y() - patch.v0) / patch.cell_u)));
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        const Eigen::Vector2d x(patch.u0 + i * patch.cell_u, patch.v0 + j * patch.cell_u);
        // Barycentric coordinates; a small tolerance keeps vertices on shared edges.
        const double w1 =
            ((x - p[0]).x() * (p[2] - p[0]).y() - (x - p[0]).y() * (p[2] - p[0]).x()) / det;
        const double w2 =
            ((p[1] - p[0]).x() * (x - p[0]).y() - (p[1] - p[0]).y() * (x - p[0]).x()) / det;
        const double w0 = 1 - w1 - w2;
        constexpr double kEps = -1e-9;
        if (w0 < kEps || w1 < kEps || w2 < kEps) continue;
        const size_t v = static_cast<size_t>(j) * patch.cols + i;
        patch.h[v] = static_cast<float>(w0 * hv[0] + w1 * hv[1] + w2 * hv[2]);
        in_hull[v] = 1;
      }
    }
  }

  // Eq. 5: a vertex is usable when it is inside the hull, in front of the camera and projects
  // inside the image.
  const Isometry3 T_cam_world = T_world_cam.inverse();
  patch.valid.assign(nv, 0);
  for (size_t v = 0; v < nv; ++v) {
    if (!in_hull[v]) continue;
    const Eigen::Vector3d p_cam = T_cam_world * patch.VertexWorld(static_cast<int>(v));
    if (p_cam.z() <= 1e-9) continue;
    patch.valid[v] = image.Contains(project(p_cam));
  }
  for (int j = 0; j + 1 < patch.rows; ++j) {
    for (int i = 0; i + 1 < patch.cols; ++i) {
      const int a = j * patch.cols + i, b = a + 1, c2 = a + patch.cols, d = c2 + 1;
      // Counter-clockwise seen from above (+n): e_u x e_v = n.
      if (patch.valid[a] && patch.valid[b] && patch.valid[d]) patch.triangles.emplace_back(a, b, d);
      if (patch.valid[a] && patch.valid[d] && patch.valid[c2])
        patch.triangles.emplace_back(a, d, c2);
    }
  }
  if (static_cast<int>(patch.triangles.size()) > options.max_triangles) {
    patch.triangles.resize(options.max_triangles);  // only by rounding at the cap's edge
  }
  if (patch.triangles.empty()) return std::nullopt;
  return patch;
}

}  // namespace egoexo::ground
