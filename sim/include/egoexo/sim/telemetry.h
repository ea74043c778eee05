// The synthetic dive's telemetry, as a BlueROV2 would report it (docs/TELEMETRY.md "The
// simulator's telemetry"): depth from the pressure sensor, the autopilot's attitude and a
// downward altimeter's range to the true seabed, each with the noise of the real sensor, and the
// truth beside it. A pure function of (options, time): the same seed gives the same samples.
//
// Threading: const methods only; any thread.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "egoexo/common/transform.h"
#include "egoexo/sim/path.h"
#include "egoexo/sim/world.h"
#include "egoexo/telemetry/telemetry_log.h"

namespace egoexo::sim {

struct SimTelemetryOptions {
  double surface_z_m = 10.0;               // the water surface in the world frame: depth = this - z
  double depth_noise_m = 0.02;             // Bar30 depth noise (1 sigma)
  double attitude_noise_deg = 0.5;         // roll, pitch and yaw noise (1 sigma)
  double heading_bias_deg = 3.0;           // compass offset at the start of the dive
  double heading_drift_deg_per_min = 1.0;  // and its slow drift
  double range_noise_fraction = 0.03;      // altimeter noise, a fraction of the range (1 sigma)
  double range_max_m = 30.0;               // no echo beyond this
  double rock_dropout = 0.5;               // chance of no echo when the beam falls on a rock
  // The altimeter in the body frame (FLU, metres), looking straight down (body -z).
  Eigen::Vector3d altimeter_position_body_m{0.0, 0.0, -0.1};
  double rate_hz = 10.0;  // samples per second of each sensor (the files' rows)
  uint32_t seed = 1;
  void Check() const;  // throws InputError
};

// One sample time's true values (the truth the estimate is measured against).
struct TelemetryTruth {
  double t_s = 0;
  double depth_m = 0;
  Eigen::Matrix3d R_world_body = Eigen::Matrix3d::Identity();
  double range_m = 0;  // along the altimeter's beam to the seabed (infinity: no hit)
};

class SimulatedTelemetry {
 public:
  // `world` and `path` must outlive this.
  SimulatedTelemetry(const World& world, const VehiclePath& path, SimTelemetryOptions options);
  // The sensors' readings at dive time t (s): noise drawn per sample index round(t * rate_hz).
  telemetry::TelemetryRow At(double t_s, TelemetryTruth* truth = nullptr) const;
  // Every sample in [t0, t1] at rate_hz, times shifted by `clock_offset_s` (a UNIX start time
  // for a tlog).
  std::vector<telemetry::TelemetryRow> Series(double t0_s, double t1_s,
                                              double clock_offset_s = 0) const;
  // The altimeter's true range along body -z from T_world_body (infinity when it misses).
  double TrueRange(const Isometry3& T_world_body) const;
  const SimTelemetryOptions& options() const { return options_; }

 private:
  const World& world_;
  const VehiclePath& path_;
  SimTelemetryOptions options_;
};

}  // namespace egoexo::sim
