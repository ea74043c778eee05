// Pinhole camera intrinsics, and the radial-tangential (Brown-Conrady, OpenCV's 5-parameter)
// distortion model used by ORB-SLAM3's "PinHole" cameras.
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

// Radial-tangential distortion of normalised image coordinates (x, y) = (X/Z, Y/Z):
//   r² = x² + y², radial = 1 + k1 r² + k2 r⁴ + k3 r⁶
//   x_d = x radial + 2 p1 x y + p2 (r² + 2 x²),  y_d = y radial + p1 (r² + 2 y²) + 2 p2 x y
// Pixels: u = fx x_d + cx, v = fy y_d + cy (OpenCV's convention).
struct RadTanDistortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;

  bool IsZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
  Eigen::Vector2d Distort(const Eigen::Vector2d& xy) const;
  // Inverse of Distort by fixed-point iteration (converges for the mild-to-strong barrel
  // distortion of real cameras within their field of view); accurate to ~1e-10.
  Eigen::Vector2d Undistort(const Eigen::Vector2d& xy_distorted) const;
};

// A pinhole camera with optional distortion: what a real ROV camera is.
struct CameraModel {
  PinholeIntrinsics K;
  RadTanDistortion distortion;

  // Pixel of a point in the camera frame (z > 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_cam) const;
  // Ray through pixel `uv`, z = 1 (not normalised).
  Eigen::Vector3d Unproject(const Eigen::Vector2d& uv) const;
};

}  // namespace egoexo
