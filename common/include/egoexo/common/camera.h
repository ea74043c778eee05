// Pinhole camera intrinsics (no distortion; slam/ adds distortion models).
//
// Pixel convention (OpenCV): the centre of pixel (col, row) is at u = col, v = row, so the image
// centre is ((width - 1) / 2, (height - 1) / 2).
#pragma once

#include <Eigen/Core>

namespace egoexo {

struct PinholeIntrinsics {
  double fx = 0, fy = 0;  // focal lengths, pixels
  double cx = 0, cy = 0;  // principal point, pixels
  int width = 0, height = 0;

  // Square pixels, principal point at the image centre, `fov_y_deg` across the image height.
  static PinholeIntrinsics FromVerticalFov(double fov_y_deg, int width, int height);
  static PinholeIntrinsics FromHorizontalFov(double fov_x_deg, int width, int height);

  // u = K p_cam / z. The caller ensures p_cam.z() > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& p_cam) const {
    return {fx * p_cam.x() / p_cam.z() + cx, fy * p_cam.y() / p_cam.z() + cy};
  }
  // Ray through pixel `uv`, in the camera frame, with z = 1 (not normalised).
  Eigen::Vector3d Unproject(const Eigen::Vector2d& uv) const {
    return {(uv.x() - cx) / fx, (uv.y() - cy) / fy, 1.0};
  }
  bool Contains(const Eigen::Vector2d& uv) const {
    return uv.x() >= -0.5 && uv.y() >= -0.5 && uv.x() < width - 0.5 && uv.y() < height - 0.5;
  }
};

}  // namespace egoexo
