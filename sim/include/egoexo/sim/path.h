// Scripted vehicle paths: smooth closed curves through waypoints, travelled at constant speed.
// Pure functions of time; any thread may call them.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "egoexo/common/transform.h"
#include "egoexo/sim/seabed.h"

namespace egoexo::sim {

// A closed centripetal Catmull-Rom curve through `waypoints_xy` in the horizontal plane,
// parametrised by arc length (metres).
class SplinePath2d {
 public:
  explicit SplinePath2d(const std::vector<Eigen::Vector2d>& waypoints_xy, double sample_m = 0.02);
  double length_m() const { return cumulative_m_.back(); }
  // Position and unit tangent at arc length `s_m` (wraps around the loop).
  Eigen::Vector2d PositionAt(double s_m) const;
  Eigen::Vector2d TangentAt(double s_m) const;

 private:
  std::vector<Eigen::Vector2d> samples_;
  std::vector<double> cumulative_m_;
};

struct SurveyOptions {
  double leg_length_m = 12.0;  // lawnmower legs along x
  double leg_spacing_m = 2.5;  // between legs, along y
  int legs = 4;                // even, so the loop closes
  double speed_m_s = 0.3;      // paper's ROV speeds: 0.2-0.5 m/s
  double altitude_m = 1.2;     // above the smooth seabed
  Eigen::Vector2d start_xy{-6.0, -3.0};
};

// A lawnmower survey over the seabed: T_world_body (FLU body, see procedural_rov.h) at time t.
class LawnmowerSurvey {
 public:
  LawnmowerSurvey(const Seabed& seabed, const SurveyOptions& options);
  Isometry3 T_world_body(double t_s) const;
  double period_s() const { return path_.length_m() / options_.speed_m_s; }

 private:
  const Seabed& seabed_;
  SurveyOptions options_;
  SplinePath2d path_;
};

}  // namespace egoexo::sim
