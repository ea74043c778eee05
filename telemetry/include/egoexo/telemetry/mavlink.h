// A MAVLink v1/v2 decoder for the messages a BlueROV2 (ArduSub) sends about where it is: depth,
// attitude and altimeter range (docs/TELEMETRY.md). Written from the published message definitions
// (common.xml, ardupilotmega.xml): Debian packages no MAVLink library. The bytes come from the
// network or a file and are untrusted: every frame's length, CRC (with its message's CRC_EXTRA)
// and system id are checked, and a frame that fails is counted and dropped, never trusted.
//
// Threading: a MavlinkParser belongs to one thread; the free functions are pure.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace egoexo::telemetry {

// Message ids and their CRC_EXTRA seeds (from the definitions; the real logs confirm them: a
// wrong seed fails every CRC of that message).
enum MavlinkId : uint32_t {
  kHeartbeat = 0,
  kSystemTime = 2,
  kScaledPressure = 29,
  kAttitude = 30,
  kGlobalPositionInt = 33,
  kVfrHud = 74,
  kDistanceSensor = 132,
  kScaledPressure2 = 137,
  kScaledPressure3 = 143,
  kRangefinder = 173,
  kAhrs2 = 178,
};
// CRC_EXTRA and the full (untruncated, base plus extension) payload length of a known message;
// nothing for an id this decoder does not know.
struct MavlinkMessageInfo {
  uint8_t crc_extra = 0;
  uint8_t length = 0;  // bytes of the full payload, extensions included
  const char* name = "";
};
std::optional<MavlinkMessageInfo> MessageInfo(uint32_t msgid);

// CRC-16/MCRF4XX (X.25) as MAVLink accumulates it; `crc` starts at 0xFFFF.
uint16_t CrcAccumulate(uint16_t crc, const uint8_t* data, size_t size);

// One frame that passed its checks. The payload is zero-extended to the message's full length
// (MAVLink 2 drops trailing zero bytes on the wire).
struct MavlinkFrame {
  int version = 2;  // 1 (0xFE) or 2 (0xFD)
  uint8_t seq = 0, sysid = 0, compid = 0;
  uint32_t msgid = 0;
  std::vector<uint8_t> payload;
};

// The messages decoded, in SI-adjacent units as MAVLink defines them; the field names are the
// definitions' with their units appended.
struct Heartbeat {
  uint32_t custom_mode = 0;
  uint8_t type = 0, autopilot = 0, base_mode = 0, system_status = 0;
};
struct SystemTime {
  uint64_t time_unix_us = 0;  // 0 when the vehicle has no wall clock
  uint32_t time_boot_ms = 0;
};
struct Attitude {  // NED/FRD Euler angles, rad
  uint32_t time_boot_ms = 0;
  float roll_rad = 0, pitch_rad = 0, yaw_rad = 0;
};
struct ScaledPressure {  // index 1, 2 (ArduSub: the external Bar30) or 3
  int index = 1;
  uint32_t time_boot_ms = 0;
  float press_abs_hpa = 0;
  int16_t temperature_cdeg = 0;
};
struct GlobalPositionInt {
  uint32_t time_boot_ms = 0;
  int32_t relative_alt_mm = 0;  // above home: minus the depth for a submarine
  uint16_t hdg_cdeg = 0;        // 65535: unknown
};
struct VfrHud {
  float alt_m = 0;  // minus the depth for a submarine
  int16_t heading_deg = 0;
};
struct DistanceSensor {
  uint32_t time_boot_ms = 0;
  uint16_t min_distance_cm = 0, max_distance_cm = 0, current_distance_cm = 0;
  uint8_t orientation = 0;  // MAV_SENSOR_ORIENTATION; 25 = PITCH_270, straight down
};
struct Rangefinder {
  float distance_m = 0;
};
struct Ahrs2 {
  float roll_rad = 0, pitch_rad = 0, yaw_rad = 0, altitude_m = 0;
};
using MavlinkMessage = std::variant<Heartbeat, SystemTime, Attitude, ScaledPressure,
                                    GlobalPositionInt, VfrHud, DistanceSensor, Rangefinder, Ahrs2>;
// The message in a checked frame (nothing for an id without a decoder).
std::optional<MavlinkMessage> Decode(const MavlinkFrame& frame);

// What became of the bytes: frames kept, and why the rest were dropped.
struct MavlinkStats {
  uint64_t frames = 0;         // passed every check (and the system id)
  uint64_t crc_failed = 0;     // known message, CRC mismatch (or the wrong CRC_EXTRA)
  uint64_t truncated = 0;      // the frame ends before its declared length
  uint64_t too_long = 0;       // payload longer than the message's definition
  uint64_t unknown_id = 0;     // a message this decoder has no definition for (not checkable)
  uint64_t other_system = 0;   // valid, but from a system other than the vehicle's
  uint64_t garbage_bytes = 0;  // bytes skipped looking for a start marker
  uint64_t signed_frames = 0;  // MAVLink 2 signed frames (kept; the signature is not verified)
  std::map<uint32_t, uint64_t> by_id;             // frames kept, per message id
  std::map<uint32_t, uint64_t> crc_failed_by_id;  // CRC failures, per announced message id
  std::string Describe() const;                   // one line for a person
};

// Reads frames out of a byte stream: UDP datagrams or a serial/TCP stream, in pieces of any size.
// Bytes that are not a checkable frame are skipped and counted (the parser then looks for the
// next start marker, so a corrupted frame costs itself and no more).
class MavlinkParser {
 public:
  // `sysid`: the vehicle's system id (ArduSub's SYSID_THISMAV, 1 by default); frames of other
  // systems are counted in other_system and dropped. 0 accepts every system.
  explicit MavlinkParser(uint8_t sysid = 1) : sysid_(sysid) {}
  // Appends `size` bytes and returns the frames they complete.
  std::vector<MavlinkFrame> Feed(const uint8_t* data, size_t size);
  // Parses one datagram on its own: a frame cut off at its end is truncated, not kept for the next.
  std::vector<MavlinkFrame> FeedDatagram(const uint8_t* data, size_t size);
  // One frame that starts at data[0] and fills `size` bytes (a tlog record's): no resync inside.
  std::optional<MavlinkFrame> FeedRecord(const uint8_t* data, size_t size);
  const MavlinkStats& stats() const { return stats_; }

 private:
  enum class Step { kFrame, kNeedMore, kSkip };
  Step TryFrame(size_t at, bool final, MavlinkFrame* frame, size_t* consumed);
  std::vector<MavlinkFrame> Drain(bool final);

  uint8_t sysid_;
  std::vector<uint8_t> buffer_;
  MavlinkStats stats_;
};

// Encodes a frame (MAVLink 2, trailing payload zeros truncated, or MAVLink 1) for a known message:
// the simulator's telemetry and the tests. `payload` is the message's full payload.
std::vector<uint8_t> EncodeFrame(uint32_t msgid, const std::vector<uint8_t>& payload, uint8_t sysid,
                                 uint8_t compid, uint8_t seq, int version = 2);
// The full payload of each message the simulator sends (little-endian, MAVLink field order).
std::vector<uint8_t> Payload(const Attitude& m);
std::vector<uint8_t> Payload(const ScaledPressure& m);
std::vector<uint8_t> Payload(const GlobalPositionInt& m);
std::vector<uint8_t> Payload(const VfrHud& m);
std::vector<uint8_t> Payload(const DistanceSensor& m);
std::vector<uint8_t> Payload(const Heartbeat& m);
std::vector<uint8_t> Payload(const SystemTime& m);

}  // namespace egoexo::telemetry
