// The textured 2.5D patch of one keyframe (the paper's Eqs. 3-5): the ground points in a local
// plane frame, their heights interpolated linearly over a Delaunay triangulation onto a regular
// grid, and the grid's triangles kept where they project into the image and lie inside the
// convex hull of the ground points. Pure geometry: any thread.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <vector>

#include "egoexo/ground/ground_options.h"
#include "egoexo/ground/plane.h"

namespace egoexo::ground {

// Pixel of a point in the camera frame (z > 0), the calibration's lens model included.
using ProjectFn = std::function<Eigen::Vector2d(const Eigen::Vector3d& p_cam)>;

struct ImageSize {
  int width = 0, height = 0;
  bool Contains(const Eigen::Vector2d& uv) const {
    return uv.x() >= 0 && uv.y() >= 0 && uv.x() <= width - 1 && uv.y() <= height - 1;
  }
};

// The projection and image size of a pinhole camera with radial-tangential distortion.
inline ProjectFn ProjectorOf(const CameraModel& camera) {
  return [camera](const Eigen::Vector3d& p_cam) { return camera.Project(p_cam); };
}
inline ImageSize ImageSizeOf(const CameraModel& camera) {
  return {camera.K.width, camera.K.height};
}

struct GroundPatch {
  // The local plane frame: anchor x0 (the camera centre's foot on the plane) and the orthonormal
  // basis {e_u, e_v, n}; a point is x0 + u e_u + v e_v + h n.
  Eigen::Vector3d x0_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d e_u = Eigen::Vector3d::UnitX(), e_v = Eigen::Vector3d::UnitY();
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  double cell_u = 0;           // grid spacing (the option, or coarser to respect the triangle cap)
  double u0 = 0, v0 = 0;       // plane coordinates of vertex (0, 0)
  int cols = 0, rows = 0;      // vertices; vertex (i, j) at (u0 + i cell, v0 + j cell)
  std::vector<float> h;        // per vertex, row-major in j (height along n)
  std::vector<uint8_t> valid;  // per vertex: inside the hull, in front, inside the image
  std::vector<Eigen::Vector3i> triangles;  // vertex indices (j * cols + i), all three valid

  Eigen::Vector3d VertexWorld(int index) const {
    const int i = index % cols, j = index / cols;
    return x0_world + (u0 + i * cell_u) * e_u + (v0 + j * cell_u) * e_v + double(h[index]) * n;
  }
};

// Builds the patch of `ground_points_world` (the plane's labelled ground points) seen from
// `T_world_cam`. Nothing when fewer than three points span an area or no triangle survives.
std::optional<GroundPatch> BuildPatch(const Plane& plane, const Isometry3& T_world_cam,
                                      const std::vector<Eigen::Vector3d>& ground_points_world,
                                      const ProjectFn& project, const ImageSize& image,
                                      const PatchOptions& options);

}  // namespace egoexo::ground
