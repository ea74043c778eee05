// Writers for a synthetic dive's files (OpenCV FileStorage YAML, like ORB-SLAM3's settings).
// Each throws InputError naming the file if it cannot be written.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "egoexo/common/camera.h"
#include "egoexo/common/image.h"
#include "egoexo/sim/seabed.h"

namespace egoexo::sim {

// ORB-SLAM3 settings, "PinHole" camera: Camera.fx/fy/cx/cy, Camera.k1/k2/p1/p2(/k3),
// Camera.width/height, Camera.fps, Camera.RGB.
void WriteCalibration(const std::string& path, const CameraModel& camera, double fps);

// The seabed's true heights on its vertex grid: origin_x_m, origin_y_m (vertex (0, 0)),
// step_m, and `heights` (rows = y, cols = x, CV_32F, metres, world z).
void WriteHeightMap(const std::string& path, const Seabed& seabed);

struct HeightMap {
  double origin_x_m = 0, origin_y_m = 0, step_m = 0;
  int rows = 0, cols = 0;
  std::vector<float> heights;  // row-major
  // Height at (x, y), interpolated exactly as the seabed mesh is (GridHeightAt).
  double At(double x_m, double y_m) const;
};
HeightMap ReadHeightMap(const std::string& path);

// A rendered frame as OpenCV's 8-bit BGR image (a copy): what image files, video and the SLAM
// take.
cv::Mat ToBgr(const ImageRgb8& image);

}  // namespace egoexo::sim
