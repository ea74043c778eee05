// The vehicle's telemetry as time series (docs/TELEMETRY.md): depth, attitude and altimeter
// range, each sampled at its own times, interpolated to a camera frame's time. The readers and
// writers of the two file formats: a QGroundControl/MAVProxy .tlog (timestamped MAVLink) and a
// plain CSV (t_s, depth_m, roll_deg, pitch_deg, yaw_deg, altitude_m; empty cells allowed).
//
// Times: seconds on the telemetry's own clock (UNIX time for a tlog and a live link; whatever the
// CSV says). Threading: a TelemetryLog is a value; share it read-only, or guard it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "egoexo/telemetry/mavlink.h"

namespace egoexo::telemetry {

// Where a depth comes from, best first: ArduSub's own depth estimate (from the Bar30) in
// GLOBAL_POSITION_INT or VFR_HUD, else the Bar30's pressure (SCALED_PRESSURE2) against the first
// reading (the surface, when logging starts there), else a file's depth column.
enum class DepthSource { kFile, kGlobalPosition, kVfrHud, kPressure };

struct TelemetryLogOptions {
  // Samples further apart than this are not interpolated across: a dropout, or the telemetry
  // stopped (s).
  double max_gap_s = 1.0;
  double water_density_kg_m3 = 997.0;  // depth from pressure: fresh water (1025 for sea water)
  // The altimeter's readings farther than this are dropouts (m; the Ping sonar's range is 30 m
  // in its default mode).
  double max_range_m = 30.0;
  void Check() const;  // throws InputError
};

// What one MAVLink message says about depth, attitude and range (most say nothing).
struct MessageValues {
  std::optional<double> depth_m;  // from GLOBAL_POSITION_INT or VFR_HUD (`depth_source`)
  DepthSource depth_source = DepthSource::kFile;
  std::optional<double> bar30_hpa;         // SCALED_PRESSURE2's absolute pressure
  std::optional<Eigen::Vector3d> rpy_rad;  // ATTITUDE: NED/FRD roll, pitch, yaw
  std::optional<double> range_m;           // a downward altimeter; NaN: no echo
};
MessageValues ValuesOf(const MavlinkMessage& message);

struct AttitudeSample {
  double t_s = 0;
  Eigen::Quaterniond q_world_body;  // ENU world, FLU body (from ArduSub's NED/FRD angles)
};

class TelemetryLog {
 public:
  explicit TelemetryLog(TelemetryLogOptions options = {}) : options_(options) {}

  // Samples in time order (an older one than the last is dropped: a link resends, a log repeats).
  void AddDepth(double t_s, double depth_m, DepthSource source = DepthSource::kFile);
  void AddAttitude(double t_s, double roll_rad, double pitch_rad, double yaw_rad);  // NED/FRD
  // A downward altimeter's range (m); NaN for a reading with no echo.
  void AddRange(double t_s, double range_m);
  // One decoded MAVLink message received at `t_s` (the tlog record's or the arrival time).
  void Add(double t_s, const MavlinkMessage& message);

  // Interpolated to `t_s` (depth and range linearly, attitude by slerp); nothing outside the
  // samples, across a gap longer than max_gap_s or next to a range dropout.
  std::optional<double> DepthAt(double t_s) const;
  std::optional<Eigen::Quaterniond> AttitudeAt(double t_s) const;
  std::optional<double> RangeAt(double t_s) const;

  bool empty() const { return Depth().empty() && attitude_.empty() && range_.empty(); }
  // The first and last sample time over every channel (NaN when empty).
  double begin_s() const;
  double end_s() const;
  size_t depth_samples() const { return Depth().size(); }
  size_t attitude_samples() const { return attitude_.size(); }
  size_t range_samples() const { return range_.size(); }
  std::optional<DepthSource> depth_source() const;
  std::string Describe() const;  // channels, counts and the time span, for a person
  const TelemetryLogOptions& options() const { return options_; }

  struct Scalar {
    double t_s = 0, value = 0;
  };

 private:
  const std::vector<Scalar>& Depth() const;  // the best source's series

  TelemetryLogOptions options_;
  std::vector<Scalar> depth_[4];  // by DepthSource
  double surface_hpa_ = 0;        // the first SCALED_PRESSURE2 reading
  std::vector<AttitudeSample> attitude_;
  std::vector<Scalar> range_;
};

// A .tlog: records of an 8-byte big-endian UNIX time (µs) and one MAVLink frame. Frames from
// systems other than `sysid` (0: any) and frames that fail their checks are counted in `stats`
// and skipped. Throws InputError naming the file for one that cannot be read, holds no record, or
// has no depth, attitude or range of the vehicle.
TelemetryLog ReadTlog(const std::string& path, uint8_t sysid, const TelemetryLogOptions& options,
                      MavlinkStats* stats = nullptr);
// The CSV: a header naming t_s and any of depth_m, roll_deg, pitch_deg, yaw_deg, altitude_m (an
// unknown or repeated column is an error); then one row per time, with empty cells where a value
// is missing (roll, pitch and yaw come together). Throws InputError naming the line and column of
// the first problem.
TelemetryLog ReadTelemetryCsv(const std::string& path, const TelemetryLogOptions& options);
// Either, by content: a file whose first line starts with "t_s" is a CSV.
TelemetryLog ReadTelemetryFile(const std::string& path, uint8_t sysid,
                               const TelemetryLogOptions& options);

// Writers (the simulator's telemetry). A row or record per sample time.
struct TelemetryRow {
  double t_s = 0;
  std::optional<double> depth_m;
  std::optional<Eigen::Vector3d> rpy_rad;  // NED/FRD roll, pitch, yaw
  std::optional<double> altitude_m;        // downward range; none: no echo
};
std::string TelemetryCsv(const std::vector<TelemetryRow>& rows);
// MAVLink 2 from system 1 (ArduSub's autopilot component): HEARTBEAT every second, ATTITUDE,
// VFR_HUD and GLOBAL_POSITION_INT for the depth, DISTANCE_SENSOR (downward, 0 cm: no echo).
std::vector<uint8_t> TelemetryTlog(const std::vector<TelemetryRow>& rows);

}  // namespace egoexo::telemetry
