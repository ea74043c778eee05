// Camera calibration for SLAM: the pixel intrinsics, the lens distortion model and the frame rate,
// read from an ORB-SLAM3 settings file (`Camera.fx` or `Camera1.fx` style, OpenCV FileStorage
// YAML) or from a EuRoC `sensor.yaml`. Any thread may call these; a Calibration is immutable.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "egoexo/common/camera.h"

namespace egoexo::slam {

enum class LensModel {
  kPinholeRadTan,       // OpenCV / ORB-SLAM3 "PinHole": k1 k2 p1 p2 [k3]
  kFisheyeEquidistant,  // Kannala-Brandt / ORB-SLAM3 "KannalaBrandt8": k1 k2 k3 k4
};

struct Calibration {
  LensModel model = LensModel::kPinholeRadTan;
  PinholeIntrinsics K;             // fx fy cx cy (pixels) and the image size
  std::vector<double> distortion;  // radtan: k1 k2 p1 p2 k3 (5 values); fisheye: k1..k4 (4)
  double fps = 0;                  // Camera.fps / rate_hz; 0 when the file does not say
  std::string path;                // the file it was read from (for messages)

  bool HasDistortion() const;
  // Undistorted normalised coordinates (X/Z, Y/Z) of distorted pixels (iterative inverse,
  // accurate to well under 0.01 px inside the image even for strong barrel distortion).
  // Fisheye pixels more than 90 degrees off the optical axis have none: NaN.
  std::vector<Eigen::Vector2d> UndistortToNormalized(const std::vector<Eigen::Vector2d>& uv) const;
  // The same as pixels of the pinhole K (what the SLAM works in after extraction); without
  // distortion the pixels themselves.
  std::vector<Eigen::Vector2d> UndistortToPixels(const std::vector<Eigen::Vector2d>& uv) const;
  // Distorted pixel of a point in the camera frame (p_cam.z() > 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_cam) const;
  // A short description: "pinhole-radtan 1241x376 fx=718.9 ...".
  std::string Describe() const;
};

// Reads `path`. Throws InputError naming the file and the problem (missing file, not YAML,
// missing or non-positive fx/fy/width/height, an unknown camera type, wrong coefficient count).
Calibration LoadCalibration(const std::string& path);

// Builds a calibration from a CameraModel (the synthetic dive's camera).
Calibration CalibrationFromCameraModel(const CameraModel& camera, double fps);

}  // namespace egoexo::slam
