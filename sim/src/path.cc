#include "egoexo/sim/path.h"

#include <algorithm>
#include <cmath>

#include "egoexo/common/check.h"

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
