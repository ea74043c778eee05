#include "egoexo/telemetry/telemetry_log.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <variant>

#include "egoexo/common/error.h"
#include "egoexo/telemetry/attitude.h"

namespace egoexo::telemetry {
namespace {

constexpr double kGravity_m_s2 = 9.80665;
constexpr uint8_t kSensorPitch270 = 25;  // MAV_SENSOR_ROTATION_PITCH_270: straight down

// The samples bracketing t (nothing outside the series or across a gap longer than max_gap_s).
template <typename Sample>
std::optional<std::pair<const Sample*, const Sample*>> Bracket(const std::vector<Sample>& s,
                                                               double t_s, double max_gap_s) {
  if (s.empty() || !(t_s >= s.front().t_s) || !(t_s <= s.back().t_s)) return std::nullopt;
  auto hi = std::lower_bound(s.begin(), s.end(), t_s,
                             [](const Sample& a, double t) { return a.t_s < t; });
  if (hi == s.begin()) return std::make_pair(&*hi, &*hi);
  auto lo = hi - 1;
  if (hi->t_s - lo->t_s > max_gap_s) return std::nullopt;
  return std::make_pair(&*lo, &*hi);
}

double Fraction(double t0, double t1, double t) { return t1 > t0 ? (t - t0) / (t1 - t0) : 0.0; }

template <typename Sample>
bool InOrder(const std::vector<Sample>& s, double t_s) {
  return std::isfinite(t_s) && (s.empty() || t_s > s.back().t_s);
}

}  // namespace

void TelemetryLogOptions::Check() const {
  if (!(max_gap_s > 0)) throw InputError("telemetry max_gap_s must be > 0 (seconds)");
  if (!(water_density_kg_m3 >= 900 && water_density_kg_m3 <= 1100))
    throw InputError("water density must be in [900, 1100] kg/m^3");
  if (!(max_range_m > 0)) throw InputError("the altimeter's max_range_m must be > 0");
}

void TelemetryLog::AddDepth(double t_s, double depth_m, DepthSource source) {
  auto& s = depth_[static_cast<int>(source)];
  if (!InOrder(s, t_s) || !std::isfinite(depth_m)) return;
  s.push_back({t_s, depth_m});
}

void TelemetryLog::AddAttitude(double t_s, double roll_rad, double pitch_rad, double yaw_rad) {
  if (!InOrder(attitude_, t_s) || !std::isfinite(roll_rad) || !std::isfinite(pitch_rad) ||
      !std::isfinite(yaw_rad))
    return;
  attitude_.push_back(
      {t_s, Eigen::Quaterniond(R_world_body_FromNedEuler(roll_rad, pitch_rad, yaw_rad))});
}

void TelemetryLog::AddRange(double t_s, double range_m) {
  if (!InOrder(range_, t_s)) return;
  if (!(range_m > 0 && range_m <= options_.max_range_m)) range_m = NAN;  // no echo
  range_.push_back({t_s, range_m});
}

MessageValues ValuesOf(const MavlinkMessage& message) {
  MessageValues v;
  if (const auto* a = std::get_if<Attitude>(&message)) {
    v.rpy_rad = Eigen::Vector3d(a->roll_rad, a->pitch_rad, a->yaw_rad);
  } else if (const auto* g = std::get_if<GlobalPositionInt>(&message)) {
    v.depth_m = -g->relative_alt_mm * 1e-3;  // relative_alt: mm above home, minus the depth
    v.depth_source = DepthSource::kGlobalPosition;
  } else if (const auto* h = std::get_if<VfrHud>(&message)) {
    v.depth_m = -h->alt_m;
    v.depth_source = DepthSource::kVfrHud;
  } else if (const auto* p = std::get_if<ScaledPressure>(&message)) {
    if (p->index == 2 && std::isfinite(p->press_abs_hpa) && p->press_abs_hpa > 0)
      v.bar30_hpa = p->press_abs_hpa;
  } else if (const auto* d = std::get_if<DistanceSensor>(&message)) {
    if (d->orientation == kSensorPitch270) {  // only a downward altimeter
      const bool echo = d->current_distance_cm > 0 &&
                        d->current_distance_cm >= d->min_distance_cm &&
                        (d->max_distance_cm == 0 || d->current_distance_cm <= d->max_distance_cm);
      v.range_m = echo ? d->current_distance_cm * 0.01 : NAN;
    }
  } else if (const auto* r = std::get_if<Rangefinder>(&message)) {
    v.range_m = r->distance_m;
  }
  return v;
}

void TelemetryLog::Add(double t_s, const MavlinkMessage& message) {
  const MessageValues v = ValuesOf(message);
  if (v.rpy_rad) AddAttitude(t_s, (*v.rpy_rad)[0], (*v.rpy_rad)[1], (*v.rpy_rad)[2]);
  if (v.depth_m) AddDepth(t_s, *v.depth_m, v.depth_source);
  if (v.range_m) AddRange(t_s, *v.range_m);
  if (v.bar30_hpa) {
    if (surface_hpa_ == 0) surface_hpa_ = *v.bar30_hpa;
    // hPa -> Pa, over ρ g: metres of water above the sensor (docs/TELEMETRY.md "Depth").
    AddDepth(t_s,
             (*v.bar30_hpa - surface_hpa_) * 100.0 / (options_.water_density_kg_m3 * kGravity_m_s2),
             DepthSource::kPressure);
  }
}

const std::vector<TelemetryLog::Scalar>& TelemetryLog::Depth() const {
  for (auto source : {DepthSource::kGlobalPosition, DepthSource::kVfrHud, DepthSource::kPressure,
                      DepthSource::kFile}) {
    if (!depth_[static_cast<int>(source)].empty()) return depth_[static_cast<int>(source)];
  }
  return depth_[0];
}

std::optional<DepthSource> TelemetryLog::depth_source() const {
  for (auto source : {DepthSource::kGlobalPosition, DepthSource::kVfrHud, DepthSource::kPressure,
                      DepthSource::kFile}) {
    if (!depth_[static_cast<int>(source)].empty()) return source;
  }
  return std::nullopt;
}

std::optional<double> TelemetryLog::DepthAt(double t_s) const {
  const auto b = Bracket(Depth(), t_s, options_.max_gap_s);
  if (!b) return std::nullopt;
  const auto [lo, hi] = *b;
  return lo->value + Fraction(lo->t_s, hi->t_s, t_s) * (hi->value - lo->value);
}

std::optional<Eigen::Quaterniond> TelemetryLog::AttitudeAt(double t_s) const {
  const auto b = Bracket(attitude_, t_s, options_.max_gap_s);
  if (!b) return std::nullopt;
  const auto [lo, hi] = *b;
  return lo->q_world_body.slerp(Fraction(lo->t_s, hi->t_s, t_s), hi->q_world_body);
}

std::optional<double> TelemetryLog::RangeAt(double t_s) const {
  const auto b = Bracket(range_, t_s, options_.max_gap_s);
  if (!b) return std::nullopt;
  const auto [lo, hi] = *b;
  if (!std::isfinite(lo->value) || !std::isfinite(hi->value)) return std::nullopt;  // dropout
  return lo->value + Fraction(lo->t_s, hi->t_s, t_s) * (hi->value - lo->value);
}

double TelemetryLog::begin_s() const {
  double t = INFINITY;
  if (!Depth().empty()) t = std::min(t, Depth().front().t_s);
  if (!attitude_.empty()) t = std::min(t, attitude_.front().t_s);
  if (!range_.empty()) t = std::min(t, range_.front().t_s);
  return std::isfinite(t) ? t : NAN;
}

double TelemetryLog::end_s() const {
  double t = -INFINITY;
  if (!Depth().empty()) t = std::max(t, Depth().back().t_s);
  if (!attitude_.empty()) t = std::max(t, attitude_.back().t_s);
  if (!range_.empty()) t = std::max(t, range_.back().t_s);
  return std::isfinite(t) ? t : NAN;
}

std::string TelemetryLog::Describe() const {
  static const char* kDepthNames[] = {"file", "GLOBAL_POSITION_INT", "VFR_HUD", "SCALED_PRESSURE2"};
  const auto source = depth_source();
  size_t echoes = 0;
  for (const auto& r : range_) echoes += std::isfinite(r.value);
  char text[256];
  std::snprintf(
      text, sizeof(text),
      "%zu depth (%s), %zu attitude, %zu altimeter (%zu with an echo) samples over %.1f s",
      depth_samples(), source ? kDepthNames[static_cast<int>(*source)] : "none", attitude_.size(),
      range_.size(), echoes, empty() ? 0.0 : end_s() - begin_s());
  return text;
}

}  // namespace egoexo::telemetry
