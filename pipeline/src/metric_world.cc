#include "egoexo/pipeline/metric_world.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "egoexo/common/error.h"

namespace egoexo::pipeline {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr int kPooledKeyframes = 40;  // keyframes whose points may lie under the beam now

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle() / kDeg;
}

Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& M) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace

// One name table per enum (the scene schema's strings).
constexpr std::pair<ScaleSource, const char*> kScaleSourceNames[] = {
    {ScaleSource::kNone, "none"},
    {ScaleSource::kManual, "manual"},
    {ScaleSource::kAltimeter, "altimeter"},
    {ScaleSource::kDepth, "depth"},
    {ScaleSource::kCameraHeight, "camera_height"}};
constexpr std::pair<UpSource, const char*> kUpSourceNames[] = {
    {UpSource::kCamera, "camera"}, {UpSource::kBody, "body"}, {UpSource::kAttitude, "attitude"}};

template <typename Enum, size_t N>
const char* NameIn(const std::pair<Enum, const char*> (&table)[N], Enum value) {
  for (const auto& [e, name] : table)
    if (e == value) return name;
  return table[0].second;
}

const char* ToString(ScaleSource source) { return NameIn(kScaleSourceNames, source); }
const char* ToString(UpSource source) { return NameIn(kUpSourceNames, source); }

void MetricWorldOptions::Check() const {
  if (!altimeter_position_body_m.allFinite())
    throw InputError("the altimeter's position must be finite");
  if (!(camera_height_m >= 0 && camera_height_m < 100))
    throw InputError("camera_height_m must be in [0, 100) metres (0: not a ground robot)");
  if (min_altimeter_samples < 1 || min_depth_samples < 3)
    throw InputError("the scale needs at least 1 altimeter and 3 depth samples");
  if (!(max_relative_spread > 0 && max_relative_spread < 1))
    throw InputError("max_relative_spread must be in (0, 1)");
  if (!(min_beam_incidence > 0 && min_beam_incidence <= 1))
    throw InputError("min_beam_incidence must be in (0, 1]");
  if (!(min_depth_span_m > 0) || !(depth_huber_m > 0))
    throw InputError("min_depth_span_m and depth_huber_m must be > 0");
  if (!(gravity_outlier_deg > 0)) throw InputError("gravity_outlier_deg must be > 0");
}

Isometry3 MetricWorld::ToWorld(const Isometry3& T_slam_cam) const {
  Isometry3 T = Isometry3::Identity();
  T.linear() = R_world_slam * T_slam_cam.linear();
  T.translation() = scale.metres_per_unit * (R_world_slam * T_slam_cam.translation());
  return T;
}

Eigen::Vector3d MetricWorld::ToWorld(const Eigen::Vector3d& p_slam) const {
  return scale.metres_per_unit * (R_world_slam * p_slam);
}

std::optional<Eigen::Matrix3d> RotationWorldSlam(const std::vector<Eigen::Matrix3d>& R_slam_cam,
                                                 const std::vector<Eigen::Matrix3d>& R_world_cam,
                                                 double outlier_deg) {
  EGOEXO_CHECK(R_slam_cam.size() == R_world_cam.size());
  if (R_slam_cam.empty()) return std::nullopt;
  std::vector<Eigen::Matrix3d> samples;
  for (size_t k = 0; k < R_slam_cam.size(); ++k)
    samples.push_back(R_world_cam[k] * R_slam_cam[k].transpose());
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& R : samples) sum += R;
  Eigen::Matrix3d R = ProjectToRotation(sum);
  // Once more without the outliers (a bad attitude sample, a SLAM pose that jumped).
  Eigen::Matrix3d kept = Eigen::Matrix3d::Zero();
  int n = 0;
  for (const auto& S : samples) {
    if (AngleDeg(S, R) <= outlier_deg) {
      kept += S;
      ++n;
    }
  }
  if (n > 0) R = ProjectToRotation(kept);
  return R;
}

Eigen::Matrix3d LevelRotation(const Eigen::Vector3d& up_slam, const Eigen::Vector3d& forward_slam) {
  const Eigen::Vector3d z = up_slam.normalized();
  Eigen::Vector3d x = forward_slam - forward_slam.dot(z) * z;
  if (x.norm() < 1e-6) x = z.unitOrthogonal();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R_slam_world;
  R_slam_world << x, y, z;
  return R_slam_world.transpose();
}

std::optional<double> AltimeterScale(const ground::Plane& plane_slam,
                                     const Eigen::Vector3d& camera_slam,
                                     const Eigen::Vector3d& offset_slam_m,
                                     const Eigen::Vector3d& beam_slam, double range_m,
                                     double min_incidence) {
  const double n_u = plane_slam.n.dot(beam_slam);
  const double h_slam = plane_slam.SignedDistance(camera_slam);
  if (!(-n_u >= min_incidence) || !(h_slam > 0) || !(range_m > 0)) return std::nullopt;
  // n·(c + o/s + (r/s) u) + d = 0  =>  s = -(n·o + r n·u) / (n·c + d).
  const double s = -(plane_slam.n.dot(offset_slam_m) + range_m * n_u) / h_slam;
  if (!(s > 0) || !std::isfinite(s)) return std::nullopt;
  return s;
}

ground::Plane PlaneUnderBeam(const ground::Plane& guess, const std::vector<Eigen::Vector3d>& points,
                             const Eigen::Vector3d& camera_slam, const Eigen::Vector3d& beam_slam,
                             double radius) {
  const double n_u = guess.n.dot(beam_slam);
  if (std::abs(n_u) < 1e-6) return guess;
  const Eigen::Vector3d hit = camera_slam - guess.SignedDistance(camera_slam) / n_u * beam_slam;
  std::vector<int> near;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d d = points[i] - hit;
    // Within the radius along the plane, and within the radius of the plane (not a rock top).
    const double off = guess.n.dot(d);
    if ((d - off * guess.n).norm() < radius && std::abs(off) < radius)
      near.push_back(static_cast<int>(i));
  }
  if (near.size() < 12) return guess;
  const ground::Plane local = ground::FitPlaneLeastSquares(points, near, guess.n);
  // A local fit far from the keyframe's plane is a wall or a rock: keep the guess.
  return ground::AngleDeg(local.n, guess.n) < 30.0 ? local : guess;
}

RobustStats Robust(std::vector<double> samples) {
  RobustStats r;
  r.n = static_cast<int>(samples.size());
  if (samples.empty()) return r;
  const auto median_of = [](std::vector<double>& v) {
    const size_t m = v.size() / 2;
    std::nth_element(v.begin(), v.begin() + m, v.end());
    double med = v[m];
    if (v.size() % 2 == 0) med = 0.5 * (med + *std::max_element(v.begin(), v.begin() + m));
    return med;
  };
  r.median = median_of(samples);
  for (double& x : samples) x = std::abs(x - r.median);
  r.relative_spread = 1.4826 * median_of(samples) / std::max(std::abs(r.median), 1e-12);
  return r;
}

std::optional<DepthFit> DepthScale(const std::vector<double>& depth_m,
                                   const std::vector<double>& height_slam, double huber_m) {
  EGOEXO_CHECK(depth_m.size() == height_slam.size());
  const size_t n = depth_m.size();
  if (n < 3) return std::nullopt;
  DepthFit fit;
  fit.n = static_cast<int>(n);
  fit.span_m = *std::max_element(depth_m.begin(), depth_m.end()) -
               *std::min_element(depth_m.begin(), depth_m.end());
  std::vector<double> w(n, 1.0);
  for (int iteration = 0; iteration < 10; ++iteration) {
    // Weighted least squares of depth = a + b h (b = -s).
    double sw = 0, sh = 0, sd = 0;
    for (size_t k = 0; k < n; ++k) {
      sw += w[k];
      sh += w[k] * height_slam[k];
      sd += w[k] * depth_m[k];
    }
    const double hm = sh / sw, dm = sd / sw;
    double shh = 0, shd = 0;
    for (size_t k = 0; k < n; ++k) {
      shh += w[k] * (height_slam[k] - hm) * (height_slam[k] - hm);
      shd += w[k] * (height_slam[k] - hm) * (depth_m[k] - dm);
    }
    if (!(shh > 1e-12)) return std::nullopt;  // no vertical motion at all
    const double b = shd / shh;
    fit.s = -b;
    fit.a = dm - b * hm;
    double ss = 0;
    for (size_t k = 0; k < n; ++k) {
      const double r = depth_m[k] - (fit.a + b * height_slam[k]);
      ss += w[k] * r * r;
      w[k] = std::abs(r) <= huber_m ? 1.0 : huber_m / std::abs(r);
    }
    fit.standard_error = std::sqrt(ss / std::max<double>(1, n - 2) / shh);
  }
  return fit;
}

MetricWorldEstimator::MetricWorldEstimator(const MetricWorldOptions& options,
                                           const Isometry3& T_body_cam, double manual_scale)
    : options_((options.Check(), options)), T_body_cam_(T_body_cam), manual_scale_(manual_scale) {}

void MetricWorldEstimator::Add(MetricKeyframe keyframe) {
  Stored stored;
  // The keyframe's ground plane in SLAM units (the paper's thresholds are in SLAM units), with
  // the body's up as the normal prior: the camera is pitched down in its mount.
  const Eigen::Vector3d up_prior =
      keyframe.T_slam_cam.linear() * T_body_cam_.linear().transpose() * Eigen::Vector3d::UnitZ();
  std::vector<Eigen::Vector3d> below;
  for (const auto& p : keyframe.points_slam) {
    if (ground::ElevationDeg(keyframe.T_slam_cam, up_prior, p) < 0) below.push_back(p);
  }
  if (const auto fit = ground::FitGroundPlane(below, up_prior, ground::PlaneOptions{}))
    stored.plane = fit->plane;
  stored.keyframe = std::move(keyframe);
  keyframes_.push_back(std::move(stored));
  keyframes_.back().altimeter_scale = AltimeterSample();
}

Eigen::Matrix3d MetricWorldEstimator::Rotation(UpSource* source, bool* compass) const {
  std::vector<Eigen::Matrix3d> R_slam_cam, R_world_cam;
  for (const auto& s : keyframes_) {
    if (!s.keyframe.q_world_body) continue;
    R_slam_cam.push_back(s.keyframe.T_slam_cam.linear());
    R_world_cam.push_back(s.keyframe.q_world_body->toRotationMatrix() * T_body_cam_.linear());
  }
  const Eigen::Vector3d forward_slam =
      keyframes_.empty() ? Eigen::Vector3d::UnitZ()
                         : Eigen::Vector3d(keyframes_.front().keyframe.T_slam_cam.linear().col(2));
  if (const auto R = RotationWorldSlam(R_slam_cam, R_world_cam, options_.gravity_outlier_deg)) {
    *source = UpSource::kAttitude;
    *compass = options_.heading_from_compass;
    if (options_.heading_from_compass) return *R;
    return LevelRotation(R->transpose() * Eigen::Vector3d::UnitZ(), forward_slam);
  }
  *compass = false;
  if (keyframes_.empty()) {
    // Nothing yet: the first camera's -y, today's convention.
    *source = UpSource::kCamera;
    return LevelRotation(-Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ());
  }
  // No attitude: the body's mean up over the keyframes (an ROV is passively stable in roll and
  // pitch, so its up is gravity's on average), through the mount.
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const auto& s : keyframes_) {
    up += s.keyframe.T_slam_cam.linear() * T_body_cam_.linear().transpose() *
          Eigen::Vector3d::UnitZ();
  }
  *source = UpSource::kBody;
  return LevelRotation(up, forward_slam);
}

std::optional<double> MetricWorldEstimator::AltimeterSample() const {
  const size_t k = keyframes_.size() - 1;
  const Stored& s = keyframes_[k];
  if (!s.keyframe.range_m || !s.plane) return std::nullopt;
  const Eigen::Matrix3d R_slam_body =
      s.keyframe.T_slam_cam.linear() * T_body_cam_.linear().transpose();
  const Eigen::Vector3d offset_body_m =
      options_.altimeter_position_body_m - T_body_cam_.translation();
  const Eigen::Vector3d c = s.keyframe.T_slam_cam.translation();
  const Eigen::Vector3d beam = -R_slam_body.col(2);
  std::vector<Eigen::Vector3d> pool;
  for (size_t j = k >= kPooledKeyframes ? k - kPooledKeyframes : 0; j <= k; ++j) {
    const auto& pts = keyframes_[j].keyframe.points_slam;
    pool.insert(pool.end(), pts.begin(), pts.end());
  }
  const double h = s.plane->SignedDistance(c);
  const ground::Plane plane = PlaneUnderBeam(*s.plane, pool, c, beam, 0.3 * std::abs(h));
  return AltimeterScale(plane, c, R_slam_body * offset_body_m, beam, *s.keyframe.range_m,
                        options_.min_beam_incidence);
}

ScaleEstimate MetricWorldEstimator::FromSamples(ScaleSource source,
                                                const std::vector<double>& samples,
                                                const char* none, const char* what) const {
  ScaleEstimate e;
  e.source = source;
  const RobustStats r = Robust(samples);
  e.samples = r.n;
  if (r.n == 0) {
    e.note = none;
    return e;
  }
  e.metres_per_unit = r.median;
  e.confidence = std::min(1.0, r.n / double(options_.min_altimeter_samples)) *
                 std::max(0.0, 1.0 - r.relative_spread / (4 * options_.max_relative_spread));
  e.converged =
      r.n >= options_.min_altimeter_samples && r.relative_spread <= options_.max_relative_spread;
  if (!e.converged && what) {
    char note[160];
    std::snprintf(note, sizeof(note), "%d %s samples, spread %.1f %% (need %d within %.0f %%)", r.n,
                  what, 100 * r.relative_spread, options_.min_altimeter_samples,
                  100 * options_.max_relative_spread);
    e.note = note;
  }
  return e;
}

ScaleEstimate MetricWorldEstimator::FromAltimeter() const {
  std::vector<double> samples;
  for (const auto& s : keyframes_)
    if (s.altimeter_scale) samples.push_back(*s.altimeter_scale);
  return FromSamples(ScaleSource::kAltimeter, samples,
                     "no altimeter range over a fitted ground plane yet", "altimeter");
}

ScaleEstimate MetricWorldEstimator::FromDepth(const Eigen::Vector3d& up_slam) const {
  ScaleEstimate e;
  e.source = ScaleSource::kDepth;
  std::vector<double> depth, height;
  // The depth sensor is at the body origin, the SLAM pose is the camera's: the camera is
  // (R_world_body p_cam_body).z higher (0.2 m lower than the body when the nose is 60° down, which
  // would be 10 % of a 2 m descent).
  const Eigen::Matrix3d R_world_slam = LevelRotation(up_slam, Eigen::Vector3d::UnitZ());
  const Eigen::Matrix3d R_cam_body = T_body_cam_.linear().transpose();
  for (const auto& s : keyframes_) {
    if (!s.keyframe.depth_m) continue;
    const Eigen::Matrix3d R_world_body = R_world_slam * s.keyframe.T_slam_cam.linear() * R_cam_body;
    depth.push_back(*s.keyframe.depth_m - (R_world_body * T_body_cam_.translation()).z());
    height.push_back(up_slam.dot(s.keyframe.T_slam_cam.translation()));
  }
  const auto fit = DepthScale(depth, height, options_.depth_huber_m);
  e.samples = static_cast<int>(depth.size());
  if (!fit || !(fit->s > 0)) {
    e.note = "no vertical motion to compare with the depth";
    return e;
  }
  e.metres_per_unit = fit->s;
  const double relative_error = fit->standard_error / fit->s;
  e.confidence = std::min(1.0, fit->span_m / options_.min_depth_span_m) *
                 std::max(0.0, 1.0 - relative_error / (4 * options_.max_relative_spread));
  e.converged = fit->n >= options_.min_depth_samples && fit->span_m >= options_.min_depth_span_m &&
                relative_error <= options_.max_relative_spread;
  if (!e.converged) {
    char note[200];
    std::snprintf(note, sizeof(note),
                  "depth spans %.2f m over %d keyframes (need %.2f m and %d): the scale is not "
                  "observable from depth yet",
                  fit->span_m, fit->n, options_.min_depth_span_m, options_.min_depth_samples);
    e.note = note;
  }
  return e;
}

ScaleEstimate MetricWorldEstimator::FromCameraHeight(const Eigen::Vector3d& up_slam) const {
  std::vector<double> samples;
  for (const auto& s : keyframes_) {
    if (!s.plane || ground::AngleDeg(s.plane->n, up_slam) > 20) continue;
    const double h = s.plane->SignedDistance(s.keyframe.T_slam_cam.translation());
    if (h > 0) samples.push_back(options_.camera_height_m / h);
  }
  return FromSamples(ScaleSource::kCameraHeight, samples, "no floor plane yet", nullptr);
}

MetricWorld MetricWorldEstimator::Estimate() const {
  MetricWorld w;
  w.R_world_slam = Rotation(&w.up_source, &w.heading_from_compass);
  const Eigen::Vector3d up_slam = w.R_world_slam.transpose() * Eigen::Vector3d::UnitZ();
  if (manual_scale_ > 0) {
    w.scale.metres_per_unit = manual_scale_;
    w.scale.source = ScaleSource::kManual;
    w.scale.confidence = 1;
    w.scale.converged = true;
    return w;
  }
  // The best source that has converged; else the most confident one so far.
  std::vector<ScaleEstimate> candidates = {FromAltimeter(), FromDepth(up_slam)};
  if (options_.camera_height_m > 0) candidates.push_back(FromCameraHeight(up_slam));
  for (const auto& c : candidates) {
    if (c.converged) {
      w.scale = c;
      return w;
    }
  }
  std::string notes;
  for (const auto& c : candidates) {
    if (c.samples > 0 && c.confidence > w.scale.confidence) w.scale = c;
    if (!c.note.empty()) notes += (notes.empty() ? "" : "; ") + std::string(c.note);
  }
  if (w.scale.source == ScaleSource::kNone) w.scale.metres_per_unit = 1.0;
  w.scale.note = notes;
  return w;
}

}  // namespace egoexo::pipeline
