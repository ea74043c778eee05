#include "egoexo/sim/telemetry.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "egoexo/common/error.h"
#include "egoexo/sim/noise.h"
#include "egoexo/telemetry/attitude.h"

namespace egoexo::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

// A standard normal variate from two hashes of (sample, channel) (Box-Muller): deterministic on
// every machine.
double Gaussian(int32_t sample, int32_t channel, uint32_t seed) {
  const double u1 = std::max(HashUnit(sample, 2 * channel, seed), 1e-12);
  const double u2 = HashUnit(sample, 2 * channel + 1, seed);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

}  // namespace

void SimTelemetryOptions::Check() const {
  if (!std::isfinite(surface_z_m)) throw InputError("telemetry surface_z_m must be finite");
  if (!(depth_noise_m >= 0) || !(attitude_noise_deg >= 0) || !(range_noise_fraction >= 0))
    throw InputError("telemetry noise must be >= 0");
  if (!(range_max_m > 0)) throw InputError("telemetry range_max_m must be > 0");
  if (!(rock_dropout >= 0 && rock_dropout <= 1))
    throw InputError("telemetry rock_dropout must be in [0, 1]");
  if (!(rate_hz > 0 && rate_hz <= 1000)) throw InputError("telemetry rate_hz must be in (0, 1000]");
  if (!std::isfinite(heading_bias_deg) || !std::isfinite(heading_drift_deg_per_min))
    throw InputError("telemetry heading bias must be finite");
}

SimulatedTelemetry::SimulatedTelemetry(const World& world, const VehiclePath& path,
                                       SimTelemetryOptions options)
    : world_(world), path_(path), options_((options.Check(), options)) {}

double SimulatedTelemetry::TrueRange(const Isometry3& T_world_body) const {
  const Eigen::Vector3d o = T_world_body * options_.altimeter_position_body_m;
  const Eigen::Vector3d u = -T_world_body.linear().col(2);  // body -z
  const Seabed& seabed = world_.seabed();
  const auto above = [&](double r) {
    const Eigen::Vector3d p = o + r * u;
    return p.z() - seabed.HeightAt(p.x(), p.y());
  };
  if (above(0) <= 0) return 0;
  // March in 5 cm steps to the first crossing, then bisect to 0.1 mm.
  double lo = 0, hi = -1;
  for (double r = 0.05; r <= options_.range_max_m + 0.05; r += 0.05) {
    if (above(r) <= 0) {
      hi = r;
      break;
    }
    lo = r;
  }
  if (hi < 0) return std::numeric_limits<double>::infinity();
  while (hi - lo > 1e-4) {
    const double mid = 0.5 * (lo + hi);
    (above(mid) > 0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

telemetry::TelemetryRow SimulatedTelemetry::At(double t_s, TelemetryTruth* truth) const {
  const Isometry3 T = path_.T_world_body(t_s);
  const int32_t k = static_cast<int32_t>(std::lround(t_s * options_.rate_hz));
  const uint32_t seed = options_.seed;
  telemetry::TelemetryRow row;
  row.t_s = t_s;
  const double depth_m = options_.surface_z_m - T.translation().z();
  row.depth_m = depth_m + options_.depth_noise_m * Gaussian(k, 0, seed);
  const auto e = telemetry::NedEulerFromR_world_body(T.linear());
  const double sigma = options_.attitude_noise_deg * kDeg;
  // NED yaw grows clockwise; the bias is a compass error the estimate must not trust for up.
  const double bias =
      (options_.heading_bias_deg + options_.heading_drift_deg_per_min * t_s / 60.0) * kDeg;
  row.rpy_rad = Eigen::Vector3d(e.roll_rad + sigma * Gaussian(k, 1, seed),
                                e.pitch_rad + sigma * Gaussian(k, 2, seed),
                                e.yaw_rad + bias + sigma * Gaussian(k, 3, seed));
  const double range_m = TrueRange(T);
  bool echo = std::isfinite(range_m) && range_m <= options_.range_max_m && range_m > 0;
  if (echo) {
    // Over a rock the narrow beam's echo is often lost (a sloped, rough target).
    const Eigen::Vector3d hit =
        T * options_.altimeter_position_body_m - range_m * T.linear().col(2);
    for (const Rock& rock : world_.seabed().rocks()) {
      if (std::hypot(hit.x() - rock.x_m, hit.y() - rock.y_m) < rock.radius_m &&
          HashUnit(k, 99, seed) < options_.rock_dropout) {
        echo = false;
        break;
      }
    }
  }
  if (echo) row.altitude_m = range_m * (1.0 + options_.range_noise_fraction * Gaussian(k, 4, seed));
  if (truth) {
    truth->t_s = t_s;
    truth->depth_m = depth_m;
    truth->R_world_body = T.linear();
    truth->range_m = range_m;
  }
  return row;
}

std::vector<telemetry::TelemetryRow> SimulatedTelemetry::Series(double t0_s, double t1_s,
                                                                double clock_offset_s) const {
  std::vector<telemetry::TelemetryRow> rows;
  const int64_t k0 = static_cast<int64_t>(std::ceil(t0_s * options_.rate_hz - 1e-9));
  const int64_t k1 = static_cast<int64_t>(std::floor(t1_s * options_.rate_hz + 1e-9));
  for (int64_t k = k0; k <= k1; ++k) {
    auto row = At(k / options_.rate_hz);
    row.t_s += clock_offset_s;
    rows.push_back(row);
  }
  return rows;
}

}  // namespace egoexo::sim
