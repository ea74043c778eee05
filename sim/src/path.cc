#include "egoexo/sim/path.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "egoexo/common/check.h"
#include "egoexo/common/error.h"

namespace egoexo::sim {
namespace {

// Centripetal Catmull-Rom (alpha = 0.5) segment from p1 to p2, at t in [0, 1].
Eigen::Vector2d CatmullRom(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1,
                           const Eigen::Vector2d& p2, const Eigen::Vector2d& p3, double t) {
  auto knot = [](double ti, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return ti + std::sqrt(std::max((b - a).norm(), 1e-9));
  };
  const double t0 = 0, t1 = knot(t0, p0, p1), t2 = knot(t1, p1, p2), t3 = knot(t2, p2, p3);
  const double u = t1 + (t2 - t1) * t;
  const Eigen::Vector2d a1 = (t1 - u) / (t1 - t0) * p0 + (u - t0) / (t1 - t0) * p1;
  const Eigen::Vector2d a2 = (t2 - u) / (t2 - t1) * p1 + (u - t1) / (t2 - t1) * p2;
  const Eigen::Vector2d a3 = (t3 - u) / (t3 - t2) * p2 + (u - t2) / (t3 - t2) * p3;
  const Eigen::Vector2d b1 = (t2 - u) / (t2 - t0) * a1 + (u - t0) / (t2 - t0) * a2;
  const Eigen::Vector2d b2 = (t3 - u) / (t3 - t1) * a2 + (u - t1) / (t3 - t1) * a3;
  return (t2 - u) / (t2 - t1) * b1 + (u - t1) / (t2 - t1) * b2;
}

}  // namespace

SplinePath2d::SplinePath2d(const std::vector<Eigen::Vector2d>& w, double sample_m) {
  EGOEXO_CHECK(w.size() >= 3 && sample_m > 0);
  const size_t n = w.size();
  for (size_t i = 0; i < n; ++i) {
    const auto& p0 = w[(i + n - 1) % n];
    const auto& p1 = w[i];
    const auto& p2 = w[(i + 1) % n];
    const auto& p3 = w[(i + 2) % n];
    const int steps = std::max(2, static_cast<int>(std::ceil((p2 - p1).norm() / sample_m)));
    for (int k = 0; k < steps; ++k)
      samples_.push_back(CatmullRom(p0, p1, p2, p3, double(k) / steps));
  }
  samples_.push_back(samples_.front());  // closed
  cumulative_m_.push_back(0);
  for (size_t i = 1; i < samples_.size(); ++i) {
    cumulative_m_.push_back(cumulative_m_.back() + (samples_[i] - samples_[i - 1]).norm());
  }
}

Eigen::Vector2d SplinePath2d::PositionAt(double s) const {
  s = std::fmod(s, length_m());
  if (s < 0) s += length_m();
  const auto it = std::upper_bound(cumulative_m_.begin(), cumulative_m_.end(), s);
  const size_t i = std::clamp<size_t>(it - cumulative_m_.begin(), 1, samples_.size() - 1);
  const double seg = cumulative_m_[i] - cumulative_m_[i - 1];
  const double f = seg > 0 ? (s - cumulative_m_[i - 1]) / seg : 0.0;
  return samples_[i - 1] + f * (samples_[i] - samples_[i - 1]);
}

Eigen::Vector2d SplinePath2d::TangentAt(double s) const {
  const double ds = 0.05;
  return (PositionAt(s + ds) - PositionAt(s - ds)).normalized();
}

namespace {
std::vector<Eigen::Vector2d> LawnmowerWaypoints(const SurveyOptions& o) {
  EGOEXO_CHECK(o.legs >= 2 && o.legs % 2 == 0);
  std::vector<Eigen::Vector2d> w;
  const double turn = 0.5 * o.leg_spacing_m;  // the turn bulges this far past the leg's end
  for (int leg = 0; leg < o.legs; ++leg) {
    const double y = o.start_xy.y() + leg * o.leg_spacing_m;
    const double x0 = o.start_xy.x(), x1 = x0 + o.leg_length_m;
    if (leg % 2 == 0) {
      w.emplace_back(x0, y);
      w.emplace_back(x1, y);
      w.emplace_back(x1 + turn, y + turn);
    } else {
      w.emplace_back(x1, y);
      w.emplace_back(x0, y);
      if (leg + 1 < o.legs) w.emplace_back(x0 - turn, y + turn);
    }
  }
  // Transit back to the start, outside the surveyed strip.
  const double y_last = o.start_xy.y() + (o.legs - 1) * o.leg_spacing_m;
  w.emplace_back(o.start_xy.x() - 2 * turn, y_last - turn);
  w.emplace_back(o.start_xy.x() - 2 * turn, o.start_xy.y() + turn);
  return w;
}
}  // namespace

LawnmowerSurvey::LawnmowerSurvey(const Seabed& seabed, const SurveyOptions& options)
    : seabed_(seabed), options_(options), path_(LawnmowerWaypoints(options)) {}

Isometry3 LawnmowerSurvey::T_world_body(double t_s) const {
  const double s = t_s * options_.speed_m_s;
  const Eigen::Vector2d xy = path_.PositionAt(s);
  const Eigen::Vector2d dir = path_.TangentAt(s);
  Isometry3 T = Isometry3::Identity();
  const double z = seabed_.SmoothHeightAt(xy.x(), xy.y()) + options_.altitude_m;
  T.translation() = Eigen::Vector3d(xy.x(), xy.y(), z);
  // FLU body: x along the direction of travel, z up, level.
  T.linear() << dir.x(), -dir.y(), 0,  //
      dir.y(), dir.x(), 0,             //
      0, 0, 1;
  return T;
}

}  // namespace egoexo::sim

namespace egoexo::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

// FLU body orientation from heading (about z, from x toward y), pitch (positive nose up) and
// roll (positive right side down), applied in that order (z-y-x intrinsic).
Eigen::Matrix3d BodyRotation(double heading_rad, double pitch_rad, double roll_rad) {
  // FLU: a positive rotation about body y turns the nose DOWN, so pitch up is -y.
  return (Eigen::AngleAxisd(heading_rad, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(-pitch_rad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Isometry3 Pose(const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = R;
  T.translation() = p;
  return T;
}

double SmoothStep01(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

}  // namespace

double LawnmowerSurvey::duration_s() const { return std::numeric_limits<double>::infinity(); }

CavePath::CavePath(const World& world, double speed_m_s) : world_(world), speed_m_s_(speed_m_s) {}

double CavePath::duration_s() const {
  const auto& c = world_.options().cave_options;
  return (c.x_end_m - c.x_begin_m - 2.0) / speed_m_s_;  // 1 m margin at each end
}

Isometry3 CavePath::T_world_body(double t_s) const {
  const auto& c = world_.options().cave_options;
  t_s = std::clamp(t_s, 0.0, duration_s());
  // Arc length along x is close enough to the centreline's for a gentle meander; speed along x
  // is scaled so the vehicle's real speed stays about `speed_m_s_`.
  const double x = c.x_begin_m + 1.0 + speed_m_s_ * t_s;
  const double y = world_.CaveCentreY(x);
  const double dy_dx = (world_.CaveCentreY(x + 0.01) - world_.CaveCentreY(x - 0.01)) / 0.02;
  const double floor = world_.seabed().SmoothHeightAt(x, y);
  const double z = floor + 0.45 * c.height_m + 0.15 * std::sin(t_s / 6.0);
  const double heading = std::atan2(dy_dx, 1.0) + 8 * kDeg * std::sin(t_s / 9.0);
  const double pitch = 10 * kDeg * std::sin(t_s / 5.0 + 1.0);
  const double roll = 12 * kDeg * std::sin(t_s / 7.0 + 2.0);
  return Pose({x, y, z}, BodyRotation(heading, pitch, roll));
}

HoverPath::HoverPath(const Seabed& seabed, Eigen::Vector2d xy) : seabed_(seabed), xy_(xy) {}

double HoverPath::duration_s() const { return std::numeric_limits<double>::infinity(); }

Isometry3 HoverPath::T_world_body(double t_s) const {
  const Eigen::Vector2d drift(0.05 * std::sin(t_s / 7.0), 0.04 * std::sin(t_s / 11.0 + 1.0));
  const Eigen::Vector2d xy = xy_ + drift;
  const double z = seabed_.SmoothHeightAt(xy_.x(), xy_.y()) + 1.0 + 0.03 * std::sin(t_s / 5.0);
  const double heading = 20 * kDeg + 15 * kDeg * std::sin(t_s / 20.0);
  return Pose({xy.x(), xy.y(), z}, BodyRotation(heading, 2 * kDeg * std::sin(t_s / 3.0),
                                                2 * kDeg * std::sin(t_s / 4.0)));
}

DivePath::DivePath(const Seabed& seabed, Eigen::Vector2d start_xy)
    : seabed_(seabed), start_xy_(start_xy) {}

double DivePath::duration_s() const { return 24.0; }

Isometry3 DivePath::T_world_body(double t_s) const {
  t_s = std::clamp(t_s, 0.0, duration_s());
  // 0-8 s level at 2.5 m, 8-14 s pitch down to -60 degrees, then glide down along the nose
  // until the nose is 0.12 m above the floor, and stop there.
  const double speed = 0.25;
  const double heading = 10 * kDeg;
  const Eigen::Vector2d dir(std::cos(heading), std::sin(heading));
  const double pitch = -60 * kDeg * SmoothStep01((t_s - 8.0) / 6.0);
  // Integrate the motion along the nose with a fine fixed step (deterministic, cheap).
  Eigen::Vector3d p(start_xy_.x(), start_xy_.y(), 0);
  const double floor0 = seabed_.SmoothHeightAt(p.x(), p.y());
  p.z() = floor0 + 2.5;
  const double dt = 0.01;
  for (double t = 0; t < t_s; t += dt) {
    const double pt = -60 * kDeg * SmoothStep01((t - 8.0) / 6.0);
    const Eigen::Vector3d v(speed * std::cos(pt) * dir.x(), speed * std::cos(pt) * dir.y(),
                            speed * std::sin(pt));
    const Eigen::Vector3d next = p + std::min(dt, t_s - t) * v;
    // Stop when the nose (0.23 m ahead of the centre) comes within 0.12 m of the floor.
    const Eigen::Vector3d nose =
        next + 0.23 * Eigen::Vector3d(std::cos(pt) * dir.x(), std::cos(pt) * dir.y(), std::sin(pt));
    if (nose.z() - seabed_.HeightAt(nose.x(), nose.y()) < 0.12) break;
    p = next;
  }
  return Pose(p, BodyRotation(heading, pitch, 0));
}

const std::vector<std::string>& PathNames() {
  static const std::vector<std::string> names{"lawnmower", "cave", "hover", "dive"};
  return names;
}

std::unique_ptr<VehiclePath> MakePath(const std::string& name, const World& world) {
  if (name == "lawnmower")
    return std::make_unique<LawnmowerSurvey>(world.seabed(), SurveyOptions{});
  if (name == "hover") return std::make_unique<HoverPath>(world.seabed());
  if (name == "dive") return std::make_unique<DivePath>(world.seabed());
  if (name == "cave") {
    if (!world.options().cave) throw InputError("path 'cave' needs a world with a cave");
    return std::make_unique<CavePath>(world);
  }
  throw InputError("unknown path '" + name + "' (lawnmower, cave, hover or dive)");
}

}  // namespace egoexo::sim
