#include "egoexo/common/camera.h"

#include <Eigen/LU>
#include <cmath>

#include "egoexo/common/check.h"

namespace egoexo {

PinholeIntrinsics PinholeIntrinsics::FromVerticalFov(double fov_y_deg, int width, int height) {
  EGOEXO_CHECK(fov_y_deg > 0 && fov_y_deg < 180 && width > 0 && height > 0);
  PinholeIntrinsics K;
  K.width = width;
  K.height = height;
  K.fy = 0.5 * height / std::tan(0.5 * fov_y_deg * M_PI / 180.0);
  K.fx = K.fy;
  K.cx = 0.5 * (width - 1);
  K.cy = 0.5 * (height - 1);
  return K;
}

PinholeIntrinsics PinholeIntrinsics::FromHorizontalFov(double fov_x_deg, int width, int height) {
  EGOEXO_CHECK(fov_x_deg > 0 && fov_x_deg < 180 && width > 0 && height > 0);
  const double fx = 0.5 * width / std::tan(0.5 * fov_x_deg * M_PI / 180.0);
  const double fov_y_deg = 2.0 * std::atan(0.5 * height / fx) * 180.0 / M_PI;
  return FromVerticalFov(fov_y_deg, width, height);
}

Eigen::Vector2d RadTanDistortion::Distort(const Eigen::Vector2d& xy) const {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

Eigen::Vector2d RadTanDistortion::Undistort(const Eigen::Vector2d& xy_d) const {
  if (IsZero()) return xy_d;
  // Newton's method on f(xy) = Distort(xy) - xy_d with the analytic Jacobian.
  Eigen::Vector2d xy = xy_d;
  for (int it = 0; it < 20; ++it) {
    const double x = xy.x(), y = xy.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial_dr2 = k1 + r2 * (2 * k2 + 3 * k3 * r2);
    Eigen::Matrix2d J;
    J(0, 0) = radial + 2 * x * x * dradial_dr2 + 2 * p1 * y + 6 * p2 * x;
    J(0, 1) = 2 * x * y * dradial_dr2 + 2 * p1 * x + 2 * p2 * y;
    J(1, 0) = 2 * x * y * dradial_dr2 + 2 * p1 * x + 2 * p2 * y;
    J(1, 1) = radial + 2 * y * y * dradial_dr2 + 6 * p1 * y + 2 * p2 * x;
    const Eigen::Vector2d step = J.inverse() * (Distort(xy) - xy_d);
    xy -= step;
    if (step.squaredNorm() < 1e-24) break;
  }
  return xy;
}

Eigen::Vector2d CameraModel::Project(const Eigen::Vector3d& p_cam) const {
  const Eigen::Vector2d xy_d = distortion.Distort(p_cam.head<2>() / p_cam.z());
  return {K.fx * xy_d.x() + K.cx, K.fy * xy_d.y() + K.cy};
}

Eigen::Vector3d CameraModel::Unproject(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d xy = distortion.Undistort({(uv.x() - K.cx) / K.fx, (uv.y() - K.cy) / K.fy});
  return {xy.x(), xy.y(), 1.0};
}

}  // namespace egoexo
