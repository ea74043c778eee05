// Scripted vehicle paths: smooth closed curves through waypoints, travelled at constant speed.
// Pure functions of time; any thread may call them.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "egoexo/common/transform.h"
#include "egoexo/sim/seabed.h"
#include "egoexo/sim/world.h"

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

// A scripted vehicle motion: T_world_body (FLU body: x forward, y left, z up) at time t.
class VehiclePath {
 public:
  virtual ~VehiclePath() = default;
  virtual Isometry3 T_world_body(double t_s) const = 0;
  // Length of the scripted motion; after it the vehicle holds still (loops: infinity).
  virtual double duration_s() const = 0;
};

struct SurveyOptions {
  double leg_length_m = 12.0;            // lawnmower legs along x
  double leg_spacing_m = 2.5;            // between legs, along y
  int legs = 4;                          // even, so the loop closes
  double speed_m_s = 0.3;                // paper's ROV speeds: 0.2-0.5 m/s
  double altitude_m = 1.2;               // above the smooth seabed
  Eigen::Vector2d start_xy{-6.0, -3.0};  // the first leg runs along the pipeline (world.h)
};

// A lawnmower survey over the seabed, level flight, looping forever.
class LawnmowerSurvey : public VehiclePath {
 public:
  LawnmowerSurvey(const Seabed& seabed, const SurveyOptions& options);
  Isometry3 T_world_body(double t_s) const override;
  double duration_s() const override;
  double period_s() const { return path_.length_m() / options_.speed_m_s; }

 private:
  const Seabed& seabed_;
  SurveyOptions options_;
  SplinePath2d path_;
};

// Through the cave passage (world.h) along its centreline at mid height, with the pitch and roll
// of a pilot fighting currents: full 6-DOF. One way, then it holds.
class CavePath : public VehiclePath {
 public:
  CavePath(const World& world, double speed_m_s = 0.25);
  Isometry3 T_world_body(double t_s) const override;
  double duration_s() const override;

 private:
  const World& world_;
  double speed_m_s_;
};

// Station keeping 1 m above the floor: slow drift of a few centimetres and a slow yaw sweep.
class HoverPath : public VehiclePath {
 public:
  HoverPath(const Seabed& seabed, Eigen::Vector2d xy = {2.0, 1.0});
  Isometry3 T_world_body(double t_s) const override;
  double duration_s() const override;

 private:
  const Seabed& seabed_;
  Eigen::Vector2d xy_;
};

// Forward at 2.5 m altitude, then nose down toward the floor until the camera is a hand's width
// from it: the view is lost (tracking-loss case). Then it holds there.
class DivePath : public VehiclePath {
 public:
  DivePath(const Seabed& seabed, Eigen::Vector2d start_xy = {-4.0, 2.0});
  Isometry3 T_world_body(double t_s) const override;
  double duration_s() const override;

 private:
  const Seabed& seabed_;
  Eigen::Vector2d start_xy_;
};

// "lawnmower", "cave" (needs a world with a cave), "hover" or "dive"; InputError otherwise.
std::unique_ptr<VehiclePath> MakePath(const std::string& name, const World& world);
const std::vector<std::string>& PathNames();

}  // namespace egoexo::sim
