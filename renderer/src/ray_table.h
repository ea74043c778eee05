// The undistorted camera-frame ray of every pixel of a distorted camera, shared by both backends
// (Embree traces them; the EGL backend remaps a pinhole render through them). Internal.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "egoexo/common/camera.h"

namespace egoexo::render_internal {

struct RayTable {
  PinholeIntrinsics K;
  RadTanDistortion distortion;
  std::vector<Eigen::Vector3f> rays;  // row-major, camera frame, z = 1
  // 0 where the distortion cannot be inverted (Newton did not land back on the pixel: beyond
  // the polynomial's fold, outside the calibrated field): such pixels see nothing.
  std::vector<uint8_t> valid;
  // Bounds of the valid rays' x / z and y / z.
  Eigen::Vector2f min_xy = Eigen::Vector2f::Zero(), max_xy = Eigen::Vector2f::Zero();

  // Rebuilds the table for this camera unless it is already its table; true if it rebuilt.
  bool Update(const PinholeIntrinsics& K, const RadTanDistortion& d);
};

}  // namespace egoexo::render_internal
