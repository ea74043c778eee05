#include "egoexo/sim/output.h"

#include <cstdio>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "egoexo/common/error.h"

namespace egoexo::sim {

void WriteCalibration(const std::string& path, const CameraModel& camera, double fps) {
  // Written by hand: OpenCV's FileStorage reads ORB-SLAM3's dotted keys but will not write them.
  std::ofstream out(path);
  if (!out) throw InputError("cannot write calibration '" + path + "'");
  char buf[1024];
  std::snprintf(buf, sizeof(buf),
                "%%YAML:1.0\n"
                "# ORB-SLAM3 settings of a synthetic dive's camera (egoexo-sim)\n"
                "File.version: \"1.0\"\n"
                "Camera.type: \"PinHole\"\n"
                "Camera.fx: %.9f\nCamera.fy: %.9f\nCamera.cx: %.9f\nCamera.cy: %.9f\n"
                "Camera.k1: %.9f\nCamera.k2: %.9f\nCamera.p1: %.9f\nCamera.p2: %.9f\n"
                "Camera.k3: %.9f\n"
                "Camera.width: %d\nCamera.height: %d\nCamera.fps: %.6f\nCamera.RGB: 1\n",
                camera.K.fx, camera.K.fy, camera.K.cx, camera.K.cy, camera.distortion.k1,
                camera.distortion.k2, camera.distortion.p1, camera.distortion.p2,
                camera.distortion.k3, camera.K.width, camera.K.height, fps);
  out << buf;
  if (!out) throw InputError("error writing calibration '" + path + "'");
}

void WriteHeightMap(const std::string& path, const Seabed& seabed) {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw InputError("cannot write height map '" + path + "'");
  const int n = seabed.grid_n();
  const double half = 0.5 * seabed.options().size_m;
  fs << "frame"
     << "world, z up, metres";
  fs << "origin_x_m" << -half << "origin_y_m" << -half << "step_m" << seabed.grid_step_m();
  cv::Mat heights(n, n, CV_32F, const_cast<float*>(seabed.grid_heights().data()));
  fs << "heights" << heights;
}

HeightMap ReadHeightMap(const std::string& path) {
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw InputError("height map '" + path + "' is not readable YAML: " + e.what());
  }
  if (!fs.isOpened()) throw InputError("cannot open height map '" + path + "'");
  HeightMap map;
  cv::Mat heights;
  fs["origin_x_m"] >> map.origin_x_m;
  fs["origin_y_m"] >> map.origin_y_m;
  fs["step_m"] >> map.step_m;
  fs["heights"] >> heights;
  if (heights.empty() || heights.type() != CV_32F || heights.rows < 2 || heights.cols < 2 ||
      !(map.step_m > 0)) {
    throw InputError("height map '" + path + "' lacks step_m > 0 or a float 'heights' matrix");
  }
  map.rows = heights.rows;
  map.cols = heights.cols;
  map.heights.assign(heights.begin<float>(), heights.end<float>());
  return map;
}

cv::Mat ToBgr(const ImageRgb8& image) {
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

double HeightMap::At(double x, double y) const {
  return GridHeightAt(heights.data(), cols, rows, origin_x_m, origin_y_m, step_m, x, y);
}

}  // namespace egoexo::sim
