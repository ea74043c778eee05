// Where the vehicle's telemetry comes from (docs/TELEMETRY.md "Inputs"): a recorded .tlog or CSV
// aligned to the video's clock, MAVLink over UDP from ArduSub or BlueOS, BlueOS's mavlink2rest
// WebSocket, or the simulator. Each answers one question: what did the sensors say at this
// frame's time.
//
// Threading: At() and Describe() from the ingest thread; the live sources receive on a thread of
// their own and share the samples under a mutex.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "egoexo/sim/telemetry.h"
#include "egoexo/telemetry/telemetry_log.h"

namespace egoexo::pipeline {

struct TelemetrySample {
  std::optional<double> depth_m;
  std::optional<Eigen::Quaterniond> q_world_body;  // ENU world, FLU body
  std::optional<double> range_m;                   // downward altimeter; none: no echo
  // Seconds from the newest sample of any sensor to the frame's time (infinity: never one);
  // a live link that stopped shows here.
  double age_s = INFINITY;
  bool empty() const { return !depth_m && !q_world_body && !range_m; }
};

class TelemetrySource {
 public:
  virtual ~TelemetrySource() = default;
  // The sensors at a frame's time (seconds on the frame source's clock).
  virtual TelemetrySample At(double frame_t_s) = 0;
  virtual std::string Describe() const = 0;
  // Counters for the scene's stats ("telemetry_frames", "telemetry_dropped", ...).
  virtual void AppendStats(std::vector<std::pair<std::string, double>>* stats) const {
    (void)stats;
  }
};

// A recorded dive's telemetry file (.tlog or CSV), read whole at start (InputError naming the
// file). Aligned to the video by `offset_s` (telemetry time = frame time + offset) when given;
// else by the timestamps when the two clocks overlap; else, when the frames' clock starts near
// zero (a video or a numbered folder), the telemetry's first sample is the first frame's time, and
// it says so. Frames whose UNIX time is far from every sample get no telemetry, and a message
// once.
std::unique_ptr<TelemetrySource> FileTelemetry(const std::string& path,
                                               std::optional<double> offset_s, uint8_t sysid);
// The simulator's sensors at the dive's own time (the demo). `telemetry` must outlive it.
std::unique_ptr<TelemetrySource> SimulatorTelemetry(const sim::SimulatedTelemetry* telemetry);
// MAVLink over UDP: "udp:ADDR:PORT" binds and listens there (ArduSub's or BlueOS's router sends
// to it; udp:0.0.0.0:14550 is QGroundControl's port). Samples are stamped on arrival; At() gives
// the newest. Throws InputError for a bad spec or a port that cannot be bound.
std::unique_ptr<TelemetrySource> MavlinkUdpTelemetry(const std::string& spec, uint8_t sysid);
// The newest value of each sensor, stamped on arrival: live links (mavlink2rest) and the pilot's
// page (--telemetry page). Any thread may feed it; At() gives the newest values no older than a
// second, whatever the frame's time.
class LatestTelemetry : public TelemetrySource {
 public:
  explicit LatestTelemetry(std::string description);
  ~LatestTelemetry() override;
  // One decoded MAVLink message (the same rules as a tlog's).
  void Add(const telemetry::MavlinkMessage& message);
  void Depth(double depth_m);
  void Attitude(const Eigen::Quaterniond& q_world_body);
  void Range(double range_m);  // NaN: no echo
  TelemetrySample At(double frame_t_s) override;
  std::string Describe() const override { return description_; }

 private:
  struct State;
  std::unique_ptr<State> state_;
  std::string description_;
};

}  // namespace egoexo::pipeline
