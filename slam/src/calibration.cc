#include "egoexo/slam/calibration.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "egoexo/common/error.h"

namespace egoexo::slam {
namespace {

// The inverse distortion is solved to this many iterations / this step (normalised units), far
// below 0.01 px for any focal length a real camera has.
const cv::TermCriteria kUndistortCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 40,
                                          1e-12);

std::string FormatDouble(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// Opens `path` with cv::FileStorage. FileStorage insists on a "%YAML:1.x" first line, which
// ORB-SLAM3 settings have and EuRoC's sensor.yaml does not, so the text is read here and the
// directive added (or a YAML 1.2 "%YAML 1.2" one rewritten) before parsing from memory.
cv::FileStorage OpenYaml(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError("calibration '" + path + "': no such file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("calibration '" + path + "': cannot open the file");
  std::ostringstream text_stream;
  text_stream << in.rdbuf();
  std::string text = text_stream.str();
  if (text.rfind("%YAML:", 0) != 0) {
    if (text.rfind("%YAML", 0) == 0) {
      const size_t eol = text.find('\n');
      text = text.substr(eol == std::string::npos ? text.size() : eol + 1);
    }
    text = "%YAML:1.0\n" + text;
  }
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw InputError("calibration '" + path + "' is not readable YAML: " + e.err);
  }
  if (!fs.isOpened()) throw InputError("calibration '" + path + "' is not readable YAML");
  if (!fs.root().isMap()) throw InputError("calibration '" + path + "' is not a YAML mapping");
  return fs;
}

class Reader {
 public:
  Reader(const cv::FileStorage& fs, const std::string& path) : fs_(fs), path_(path) {}

  bool Has(const std::string& key) const { return !fs_[key].empty() && !fs_[key].isNone(); }

  // The first of `keys` that the file has, or "" when none.
  std::string FirstPresent(std::initializer_list<std::string> keys) const {
    for (const auto& key : keys) {
      if (Has(key)) return key;
    }
    return "";
  }

  double Number(const std::string& key) const {
    const cv::FileNode node = fs_[key];
    if (!node.isInt() && !node.isReal()) {
      throw InputError("calibration '" + path_ + "': '" + key + "' is not a number");
    }
    const double v = static_cast<double>(node);
    if (!std::isfinite(v)) {
      throw InputError("calibration '" + path_ + "': '" + key + "' is not finite");
    }
    return v;
  }
  double RequiredNumber(const std::string& key) const {
    if (!Has(key)) throw InputError("calibration '" + path_ + "' lacks '" + key + "'");
    return Number(key);
  }
  double OptionalNumber(const std::string& key, double fallback) const {
    return Has(key) ? Number(key) : fallback;
  }
  double Positive(const std::string& key, double v) const {
    if (!(v > 0)) {
      throw InputError("calibration '" + path_ + "': '" + key + "' must be positive, not " +
                       FormatDouble(v));
    }
    return v;
  }
  int PositiveInt(const std::string& key, double v) const {
    Positive(key, v);
    if (v != std::floor(v) || v > 1e6) {
      throw InputError("calibration '" + path_ + "': '" + key + "' must be a whole number of " +
                       "pixels, not " + FormatDouble(v));
    }
    return static_cast<int>(v);
  }
  std::string String(const std::string& key) const {
    const cv::FileNode node = fs_[key];
    if (!node.isString()) {
      throw InputError("calibration '" + path_ + "': '" + key + "' is not a string");
    }
    return static_cast<std::string>(node);
  }
  std::vector<double> Numbers(const std::string& key) const {
    const cv::FileNode node = fs_[key];
    if (!node.isSeq()) {
      throw InputError("calibration '" + path_ + "': '" + key + "' is not a list");
    }
    std::vector<double> values;
    for (const cv::FileNode& item : node) {
      if (!item.isInt() && !item.isReal()) {
        throw InputError("calibration '" + path_ + "': '" + key + "' holds a non-number");
      }
      values.push_back(static_cast<double>(item));
      if (!std::isfinite(values.back())) {
        throw InputError("calibration '" + path_ + "': '" + key + "' holds a non-finite value");
      }
    }
    return values;
  }

 private:
  const cv::FileStorage& fs_;
  std::string path_;
};

// ORB-SLAM3 settings, either the original `Camera.fx` keys or the newer (File.version "1.0")
// `Camera1.fx` keys, where the type, size and rate stay under `Camera.`.
Calibration ReadOrbSlam3(const Reader& r, const std::string& path, const std::string& prefix) {
  Calibration calib;
  calib.path = path;
  const std::string type_key = r.FirstPresent({"Camera.type", "Camera1.type"});
  const std::string type = type_key.empty() ? "PinHole" : r.String(type_key);
  if (type == "PinHole" || type == "Rectified") {
    calib.model = LensModel::kPinholeRadTan;
  } else if (type == "KannalaBrandt8") {
    calib.model = LensModel::kFisheyeEquidistant;
  } else {
    throw InputError("calibration '" + path + "': '" + type_key + "' is \"" + type +
                     "\"; expected \"PinHole\", \"Rectified\" or \"KannalaBrandt8\"");
  }
  const auto positive = [&](const std::string& name) {
    const std::string key = prefix + name;
    return r.Positive(key, r.RequiredNumber(key));
  };
  calib.K.fx = positive("fx");
  calib.K.fy = positive("fy");
  calib.K.cx = r.RequiredNumber(prefix + "cx");
  calib.K.cy = r.RequiredNumber(prefix + "cy");
  const auto size_key = [&](const std::string& name) {
    const std::string key = r.FirstPresent({"Camera." + name, prefix + name});
    return key.empty() ? "Camera." + name : key;
  };
  const std::string width_key = size_key("width"), height_key = size_key("height");
  calib.K.width = r.PositiveInt(width_key, r.RequiredNumber(width_key));
  calib.K.height = r.PositiveInt(height_key, r.RequiredNumber(height_key));
  const std::string fps_key = size_key("fps");
  calib.fps = r.OptionalNumber(fps_key, 0);
  if (calib.fps < 0) r.Positive(fps_key, calib.fps);
  if (type == "Rectified") {
    calib.distortion.assign(5, 0.0);
  } else if (calib.model == LensModel::kPinholeRadTan) {
    for (const char* name : {"k1", "k2", "p1", "p2", "k3"}) {
      calib.distortion.push_back(r.OptionalNumber(prefix + name, 0));
    }
  } else {
    for (const char* name : {"k1", "k2", "k3", "k4"}) {
      calib.distortion.push_back(r.OptionalNumber(prefix + name, 0));
    }
  }
  return calib;
}

// EuRoC / Kalibr-style sensor.yaml: intrinsics [fu, fv, cu, cv], resolution [w, h].
Calibration ReadEuroc(const Reader& r, const std::string& path) {
  Calibration calib;
  calib.path = path;
  if (r.Has("camera_model")) {
    const std::string camera_model = r.String("camera_model");
    if (camera_model != "pinhole") {
      throw InputError("calibration '" + path + "': 'camera_model' is \"" + camera_model +
                       "\"; only \"pinhole\" is supported");
    }
  }
  const std::vector<double> intrinsics = r.Numbers("intrinsics");
  if (intrinsics.size() != 4) {
    throw InputError("calibration '" + path + "': 'intrinsics' must be [fu, fv, cu, cv], not " +
                     std::to_string(intrinsics.size()) + " values");
  }
  calib.K.fx = r.Positive("intrinsics (fu)", intrinsics[0]);
  calib.K.fy = r.Positive("intrinsics (fv)", intrinsics[1]);
  calib.K.cx = intrinsics[2];
  calib.K.cy = intrinsics[3];
  if (!r.Has("resolution")) throw InputError("calibration '" + path + "' lacks 'resolution'");
  const std::vector<double> resolution = r.Numbers("resolution");
  if (resolution.size() != 2) {
    throw InputError("calibration '" + path + "': 'resolution' must be [width, height]");
  }
  calib.K.width = r.PositiveInt("resolution (width)", resolution[0]);
  calib.K.height = r.PositiveInt("resolution (height)", resolution[1]);
  calib.fps = r.OptionalNumber("rate_hz", 0);
  if (calib.fps < 0) r.Positive("rate_hz", calib.fps);

  const std::string model =
      r.Has("distortion_model") ? r.String("distortion_model") : "radial-tangential";
  const std::vector<double> coefficients = r.Has("distortion_coefficients")
                                               ? r.Numbers("distortion_coefficients")
                                               : std::vector<double>{};
  if (model == "radial-tangential" || model == "radtan") {
    calib.model = LensModel::kPinholeRadTan;
    if (!coefficients.empty() && coefficients.size() != 4 && coefficients.size() != 5) {
      throw InputError("calibration '" + path +
                       "': radial-tangential 'distortion_coefficients' needs 4 or 5 values "
                       "(k1 k2 p1 p2 [k3]), not " +
                       std::to_string(coefficients.size()));
    }
    calib.distortion = coefficients;
    calib.distortion.resize(5, 0.0);
  } else if (model == "equidistant") {
    calib.model = LensModel::kFisheyeEquidistant;
    if (!coefficients.empty() && coefficients.size() != 4) {
      throw InputError("calibration '" + path +
                       "': equidistant 'distortion_coefficients' needs 4 values (k1..k4), not " +
                       std::to_string(coefficients.size()));
    }
    calib.distortion = coefficients;
    calib.distortion.resize(4, 0.0);
  } else {
    throw InputError("calibration '" + path + "': 'distortion_model' is \"" + model +
                     "\"; expected \"radial-tangential\" or \"equidistant\"");
  }
  return calib;
}

cv::Matx33d CameraMatrix(const PinholeIntrinsics& K) {
  return cv::Matx33d(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
}

}  // namespace

bool Calibration::HasDistortion() const {
  for (double d : distortion) {
    if (d != 0) return true;
  }
  return false;
}

std::vector<Eigen::Vector2d> Calibration::UndistortToPixels(
    const std::vector<Eigen::Vector2d>& uv) const {
  if (!HasDistortion()) return uv;
  std::vector<Eigen::Vector2d> px = UndistortToNormalized(uv);
  for (Eigen::Vector2d& p : px) p = {K.fx * p.x() + K.cx, K.fy * p.y() + K.cy};
  return px;
}

std::vector<Eigen::Vector2d> Calibration::UndistortToNormalized(
    const std::vector<Eigen::Vector2d>& uv) const {
  std::vector<Eigen::Vector2d> xy(uv.size());
  if (uv.empty()) return xy;
  if (!HasDistortion()) {
    for (size_t i = 0; i < uv.size(); ++i) {
      xy[i] = {(uv[i].x() - K.cx) / K.fx, (uv[i].y() - K.cy) / K.fy};
    }
    return xy;
  }
  std::vector<cv::Point2d> src(uv.size()), dst;
  for (size_t i = 0; i < uv.size(); ++i) src[i] = {uv[i].x(), uv[i].y()};
  if (model == LensModel::kPinholeRadTan) {
    cv::undistortPoints(src, dst, CameraMatrix(K), distortion, cv::noArray(), cv::noArray(),
                        kUndistortCriteria);
  } else {
    cv::fisheye::undistortPoints(src, dst, CameraMatrix(K), distortion, cv::noArray(),
                                 cv::noArray(), kUndistortCriteria);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (size_t i = 0; i < uv.size(); ++i) {
    xy[i] = {dst[i].x, dst[i].y};
    if (model == LensModel::kFisheyeEquidistant) {
      // A fisheye pixel more than 90 degrees off the axis has no X/Z, Y/Z: OpenCV returns it
      // mirrored (tan(theta) < 0) or as its -1e6 "did not converge" marker.
      const Eigen::Vector2d xy_d((uv[i].x() - K.cx) / K.fx, (uv[i].y() - K.cy) / K.fy);
      if (!xy[i].allFinite() || xy[i].dot(xy_d) < 0 || xy[i].cwiseAbs().maxCoeff() >= 1e5) {
        xy[i] = {nan, nan};
      }
    }
  }
  return xy;
}

Eigen::Vector2d Calibration::Project(const Eigen::Vector3d& p_cam) const {
  const Eigen::Vector2d xy = p_cam.head<2>() / p_cam.z();
  Eigen::Vector2d xy_d = xy;
  if (model == LensModel::kPinholeRadTan) {
    RadTanDistortion d;
    if (distortion.size() >= 4) {
      d.k1 = distortion[0];
      d.k2 = distortion[1];
      d.p1 = distortion[2];
      d.p2 = distortion[3];
    }
    if (distortion.size() >= 5) d.k3 = distortion[4];
    xy_d = d.Distort(xy);
  } else if (distortion.size() >= 4) {
    // Equidistant (Kannala-Brandt): the image radius follows the angle from the optical axis,
    // theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8).
    const double r = xy.norm();
    if (r > 1e-12) {
      const double theta = std::atan(r);
      const double t2 = theta * theta;
      const double theta_d =
          theta * (1 + t2 * (distortion[0] +
                             t2 * (distortion[1] + t2 * (distortion[2] + t2 * distortion[3]))));
      xy_d = xy * (theta_d / r);
    }
  }
  return {K.fx * xy_d.x() + K.cx, K.fy * xy_d.y() + K.cy};
}

std::string Calibration::Describe() const {
  std::string s = model == LensModel::kPinholeRadTan ? "pinhole-radtan " : "fisheye-equidistant ";
  s += std::to_string(K.width) + "x" + std::to_string(K.height) + " fx=" + FormatDouble(K.fx) +
       " fy=" + FormatDouble(K.fy) + " cx=" + FormatDouble(K.cx) + " cy=" + FormatDouble(K.cy);
  s += model == LensModel::kPinholeRadTan ? " k1 k2 p1 p2 k3=[" : " k1..k4=[";
  for (size_t i = 0; i < distortion.size(); ++i) {
    if (i > 0) s += ' ';
    s += FormatDouble(distortion[i]);
  }
  s += "]";
  s += fps > 0 ? " fps=" + FormatDouble(fps) : " fps=unknown";
  if (!path.empty()) s += " (" + path + ")";
  return s;
}

Calibration LoadCalibration(const std::string& path) {
  const cv::FileStorage fs = OpenYaml(path);
  const Reader r(fs, path);
  if (r.Has("Camera1.fx")) return ReadOrbSlam3(r, path, "Camera1.");
  if (r.Has("Camera.fx")) return ReadOrbSlam3(r, path, "Camera.");
  if (r.Has("intrinsics")) return ReadEuroc(r, path);
  throw InputError("calibration '" + path +
                   "' lacks 'Camera.fx' (ORB-SLAM3), 'Camera1.fx' (ORB-SLAM3 v1) and "
                   "'intrinsics' (EuRoC sensor.yaml)");
}

Calibration CalibrationFromCameraModel(const CameraModel& camera, double fps) {
  Calibration calib;
  calib.model = LensModel::kPinholeRadTan;
  calib.K = camera.K;
  calib.distortion = {camera.distortion.k1, camera.distortion.k2, camera.distortion.p1,
                      camera.distortion.p2, camera.distortion.k3};
  calib.fps = fps;
  calib.path = "(camera model)";
  return calib;
}

}  // namespace egoexo::slam
