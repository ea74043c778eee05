#include "egoexo/common/camera.h"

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

}  // namespace egoexo
