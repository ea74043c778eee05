#include "egoexo/slam/calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "egoexo/common/error.h"

namespace egoexo::slam {
namespace {

// The shared data sits beside the checkout (../shared/data); EGOEXO_SOURCE_DIR is set by ctest.
std::filesystem::path SharedData() {
  const char* source = std::getenv("EGOEXO_SOURCE_DIR");
  if (source == nullptr) {
    ADD_FAILURE() << "EGOEXO_SOURCE_DIR is not set (ctest sets it to the checkout)";
    return {};
  }
  const std::filesystem::path root = std::filesystem::path(source) / ".." / "shared" / "data";
  if (!std::filesystem::is_directory(root)) {
    ADD_FAILURE() << "missing test data folder " << root;
  }
  return root;
}

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("egoexo_calib_" + name)).string();
}

std::string WriteFile(const std::string& name, const std::string& text) {
  const std::string path = TempPath(name);
  std::ofstream(path) << text;
  return path;
}

// Largest pixel error of Project(Unproject(uv)) over the image's corners, edge midpoints and
// a grid inside; only pixels within `max_radius_px` of the principal point when given.
double RoundTripErrorPx(const Calibration& calib, double max_radius_px = 1e9) {
  std::vector<Eigen::Vector2d> uv;
  const double w = calib.K.width - 1, h = calib.K.height - 1;
  for (int i = 0; i <= 20; ++i) {
    for (int j = 0; j <= 20; ++j) {
      const Eigen::Vector2d p(w * i / 20.0, h * j / 20.0);
      if ((p - Eigen::Vector2d(calib.K.cx, calib.K.cy)).norm() <= max_radius_px) uv.push_back(p);
    }
  }
  EXPECT_GT(uv.size(), 100u);
  const auto xy = calib.UndistortToNormalized(uv);
  double worst = 0;
  for (size_t i = 0; i < uv.size(); ++i) {
    const Eigen::Vector2d back = calib.Project(Eigen::Vector3d(xy[i].x(), xy[i].y(), 1.0));
    worst = std::max(worst, (back - uv[i]).norm());
  }
  return worst;
}

TEST(Calibration, LoadsKittiOrbSlam3Settings) {
  const auto root = SharedData();
  ASSERT_FALSE(root.empty());
  const auto calib = LoadCalibration((root / "kitti-odometry-00-f0-90" / "calib.yaml").string());
  EXPECT_EQ(calib.model, LensModel::kPinholeRadTan);
  EXPECT_DOUBLE_EQ(calib.K.fx, 718.856);
  EXPECT_DOUBLE_EQ(calib.K.fy, 718.856);
  EXPECT_DOUBLE_EQ(calib.K.cx, 607.1928);
  EXPECT_DOUBLE_EQ(calib.K.cy, 185.2157);
  EXPECT_EQ(calib.K.width, 1241);
  EXPECT_EQ(calib.K.height, 376);
  EXPECT_DOUBLE_EQ(calib.fps, 9.651);
  EXPECT_EQ(calib.distortion.size(), 5u);
  EXPECT_FALSE(calib.HasDistortion());
  EXPECT_NE(calib.Describe().find("1241x376"), std::string::npos) << calib.Describe();
}

TEST(Calibration, LoadsSubvoWithStrongBarrelAndRoundTripsAtTheCorners) {
  const auto root = SharedData();
  ASSERT_FALSE(root.empty());
  const auto calib = LoadCalibration((root / "subvo" / "calibration_estimated.yaml").string());
  EXPECT_EQ(calib.model, LensModel::kPinholeRadTan);
  EXPECT_DOUBLE_EQ(calib.K.fx, 1221.5);
  EXPECT_DOUBLE_EQ(calib.K.cx, 604.4);
  EXPECT_EQ(calib.K.width, 1280);
  EXPECT_EQ(calib.K.height, 720);
  EXPECT_EQ(calib.fps, 0);  // the file does not say
  ASSERT_EQ(calib.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(calib.distortion[0], -0.3277);
  EXPECT_DOUBLE_EQ(calib.distortion[1], 0.18);
  EXPECT_DOUBLE_EQ(calib.distortion[2], 0.00064);
  EXPECT_DOUBLE_EQ(calib.distortion[3], -0.00329);
  EXPECT_TRUE(calib.HasDistortion());
  EXPECT_LT(RoundTripErrorPx(calib), 0.01);
}

TEST(Calibration, LoadsEurocSensorYaml) {
  const auto root = SharedData();
  ASSERT_FALSE(root.empty());
  const auto calib = LoadCalibration((root / "euroc-v101-micro" / "cam0" / "sensor.yaml").string());
  EXPECT_EQ(calib.model, LensModel::kPinholeRadTan);
  EXPECT_DOUBLE_EQ(calib.K.fx, 458.654);
  EXPECT_DOUBLE_EQ(calib.K.fy, 457.296);
  EXPECT_DOUBLE_EQ(calib.K.cx, 367.215);
  EXPECT_DOUBLE_EQ(calib.K.cy, 248.375);
  EXPECT_EQ(calib.K.width, 752);
  EXPECT_EQ(calib.K.height, 480);
  EXPECT_DOUBLE_EQ(calib.fps, 20);
  ASSERT_EQ(calib.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(calib.distortion[0], -0.28340811);
  EXPECT_DOUBLE_EQ(calib.distortion[3], 1.76187114e-05);
  EXPECT_EQ(calib.distortion[4], 0);
  EXPECT_LT(RoundTripErrorPx(calib), 0.01);
}

TEST(Calibration, LoadsEurocSensorYamlWithoutTheYamlDirective) {
  // Kalibr / EuRoC files as published have no "%YAML:1.0" line, which FileStorage needs.
  const std::string path = WriteFile("euroc_equidistant.yaml",
                                     "sensor_type: camera\n"
                                     "rate_hz: 30\n"
                                     "resolution: [640, 480]\n"
                                     "camera_model: pinhole\n"
                                     "intrinsics: [300.5, 301.5, 320.0, 240.0]\n"
                                     "distortion_model: equidistant\n"
                                     "distortion_coefficients: [0.01, -0.02, 0.003, -0.0004]\n");
  const auto calib = LoadCalibration(path);
  EXPECT_EQ(calib.model, LensModel::kFisheyeEquidistant);
  EXPECT_DOUBLE_EQ(calib.K.fy, 301.5);
  EXPECT_EQ(calib.K.width, 640);
  EXPECT_DOUBLE_EQ(calib.fps, 30);
  ASSERT_EQ(calib.distortion.size(), 4u);
  EXPECT_DOUBLE_EQ(calib.distortion[3], -0.0004);
}

TEST(Calibration, LoadsCamera1KannalaBrandt8AndRoundTrips) {
  // ORB-SLAM3's newer settings layout (File.version "1.0"), as in its TUM-VI examples.
  const std::string path = WriteFile("kb8.yaml",
                                     "%YAML:1.0\n"
                                     "File.version: \"1.0\"\n"
                                     "Camera.type: \"KannalaBrandt8\"\n"
                                     "Camera1.fx: 190.978\n"
                                     "Camera1.fy: 190.973\n"
                                     "Camera1.cx: 254.932\n"
                                     "Camera1.cy: 256.897\n"
                                     "Camera1.k1: 0.00348238\n"
                                     "Camera1.k2: 0.000715034\n"
                                     "Camera1.k3: -0.00205323\n"
                                     "Camera1.k4: 0.000202936\n"
                                     "Camera.width: 512\n"
                                     "Camera.height: 512\n"
                                     "Camera.fps: 20\n");
  const auto calib = LoadCalibration(path);
  EXPECT_EQ(calib.model, LensModel::kFisheyeEquidistant);
  EXPECT_DOUBLE_EQ(calib.K.fx, 190.978);
  EXPECT_DOUBLE_EQ(calib.K.cy, 256.897);
  EXPECT_EQ(calib.K.width, 512);
  EXPECT_EQ(calib.K.height, 512);
  EXPECT_DOUBLE_EQ(calib.fps, 20);
  ASSERT_EQ(calib.distortion.size(), 4u);
  EXPECT_DOUBLE_EQ(calib.distortion[0], 0.00348238);
  EXPECT_DOUBLE_EQ(calib.distortion[3], 0.000202936);
  EXPECT_NE(calib.Describe().find("fisheye"), std::string::npos);
  // This TUM-VI lens sees 190 degrees: within 250 px of the centre (theta < 76 degrees) the
  // round trip holds; the image corners lie beyond 90 degrees and have no X/Z, Y/Z.
  EXPECT_LT(RoundTripErrorPx(calib, 250), 0.01);
  const auto corner = calib.UndistortToNormalized({Eigen::Vector2d(0, 0)});
  EXPECT_TRUE(std::isnan(corner[0].x())) << corner[0].transpose();
}

TEST(Calibration, FisheyeProjectFollowsTheEquidistantModel) {
  Calibration calib;
  calib.model = LensModel::kFisheyeEquidistant;
  calib.K.fx = 200;
  calib.K.fy = 210;
  calib.K.cx = 100;
  calib.K.cy = 90;
  calib.K.width = 200;
  calib.K.height = 180;
  calib.distortion = {0.1, -0.01, 0.002, -0.0003};
  const Eigen::Vector3d p(0.3, -0.4, 1.0);
  const double theta = std::atan(0.5);
  const double t2 = theta * theta;
  const double theta_d =
      theta * (1 + 0.1 * t2 - 0.01 * t2 * t2 + 0.002 * t2 * t2 * t2 - 0.0003 * t2 * t2 * t2 * t2);
  const Eigen::Vector2d uv = calib.Project(p);
  EXPECT_NEAR(uv.x(), 100 + 200 * theta_d * 0.3 / 0.5, 1e-9);
  EXPECT_NEAR(uv.y(), 90 - 210 * theta_d * 0.4 / 0.5, 1e-9);
  // The principal point maps to the optical axis.
  const auto xy = calib.UndistortToNormalized({Eigen::Vector2d(100, 90), uv});
  EXPECT_NEAR(xy[0].norm(), 0, 1e-12);
  EXPECT_NEAR((xy[1] - Eigen::Vector2d(0.3, -0.4)).norm(), 0, 1e-9);
  EXPECT_LT(RoundTripErrorPx(calib), 0.01);  // every pixel of this lens is within 90 degrees
}

TEST(Calibration, RadTanProjectMatchesCameraModel) {
  CameraModel camera;
  camera.K = PinholeIntrinsics::FromVerticalFov(70, 640, 480);
  camera.distortion.k1 = -0.2;
  camera.distortion.k2 = 0.05;
  camera.distortion.p1 = 0.001;
  camera.distortion.p2 = -0.002;
  camera.distortion.k3 = 0.01;
  const Calibration calib = CalibrationFromCameraModel(camera, 15);
  EXPECT_DOUBLE_EQ(calib.fps, 15);
  EXPECT_EQ(calib.K.width, 640);
  ASSERT_EQ(calib.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(calib.distortion[4], 0.01);
  const Eigen::Vector3d p(0.4, -0.3, 1.2);
  EXPECT_TRUE(calib.Project(p).isApprox(camera.Project(p), 1e-12));
  const auto xy = calib.UndistortToNormalized({camera.Project(p)});
  EXPECT_NEAR((xy[0] - p.head<2>() / p.z()).norm(), 0, 1e-9);
  EXPECT_LT(RoundTripErrorPx(calib), 0.01);
}

// Every bad file throws InputError whose message names the file (and what is wrong).
void ExpectInputError(const std::string& path, const std::string& must_mention) {
  try {
    LoadCalibration(path);
    ADD_FAILURE() << "expected InputError for " << path;
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(must_mention), std::string::npos) << message;
  }
}

TEST(Calibration, RejectsBadFilesNamingTheFileAndTheKey) {
  ExpectInputError(TempPath("does_not_exist.yaml"), "no such file");
  ExpectInputError(WriteFile("no_fx.yaml",
                             "%YAML:1.0\nCamera.fy: 500\nCamera.cx: 320\nCamera.cy: 240\n"
                             "Camera.width: 640\nCamera.height: 480\n"),
                   "Camera.fx");
  ExpectInputError(WriteFile("no_fy.yaml",
                             "%YAML:1.0\nCamera.fx: 500\nCamera.cx: 320\nCamera.cy: 240\n"
                             "Camera.width: 640\nCamera.height: 480\n"),
                   "Camera.fy");
  ExpectInputError(WriteFile("negative_width.yaml",
                             "%YAML:1.0\nCamera.fx: 500\nCamera.fy: 500\nCamera.cx: 320\n"
                             "Camera.cy: 240\nCamera.width: -640\nCamera.height: 480\n"),
                   "Camera.width");
  ExpectInputError(WriteFile("no_height.yaml",
                             "%YAML:1.0\nCamera.fx: 500\nCamera.fy: 500\nCamera.cx: 320\n"
                             "Camera.cy: 240\nCamera.width: 640\n"),
                   "Camera.height");
  ExpectInputError(WriteFile("zero_fx.yaml",
                             "%YAML:1.0\nCamera.fx: 0\nCamera.fy: 500\nCamera.cx: 320\n"
                             "Camera.cy: 240\nCamera.width: 640\nCamera.height: 480\n"),
                   "Camera.fx");
  ExpectInputError(WriteFile("unknown_type.yaml",
                             "%YAML:1.0\nCamera.type: \"Omni\"\nCamera.fx: 500\nCamera.fy: 500\n"
                             "Camera.cx: 320\nCamera.cy: 240\nCamera.width: 640\n"
                             "Camera.height: 480\n"),
                   "Omni");
  ExpectInputError(WriteFile("unknown_model.yaml",
                             "intrinsics: [500, 500, 320, 240]\nresolution: [640, 480]\n"
                             "distortion_model: fov\ndistortion_coefficients: [0.9]\n"),
                   "distortion_model");
  ExpectInputError(WriteFile("wrong_count.yaml",
                             "intrinsics: [500, 500, 320, 240]\nresolution: [640, 480]\n"
                             "distortion_model: equidistant\n"
                             "distortion_coefficients: [0.1, 0.2]\n"),
                   "distortion_coefficients");
  ExpectInputError(WriteFile("garbage.yaml", "this: is: [not yaml\n\x01\x02 }}{{\n"), "YAML");
  ExpectInputError(WriteFile("not_a_number.yaml",
                             "%YAML:1.0\nCamera.fx: wide\nCamera.fy: 500\nCamera.cx: 320\n"
                             "Camera.cy: 240\nCamera.width: 640\nCamera.height: 480\n"),
                   "Camera.fx");
  ExpectInputError(WriteFile("other_yaml.yaml", "%YAML:1.0\nfoo: 1\n"), "Camera.fx");
}

}  // namespace
}  // namespace egoexo::slam
