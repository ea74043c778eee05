// Fuzz target for the MAVLink decoder (issue 21: a parser of untrusted bytes). Every entry point
// that sees network or file bytes runs on the input: the stream parser (in pieces), the datagram
// parser, the tlog-record parser, the message decoders and the time series they feed.
//
// With clang: cmake -DEGOEXO_LIBFUZZER=ON (adds -fsanitize=fuzzer,address,undefined) and run
// build/bin/fuzz_mavlink CORPUS_DIR. Without it (GCC, CI) the same target is linked with
// fuzz_driver.cc, which mutates seed frames deterministically for a given number of runs.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <variant>
#include <vector>

#include "egoexo/telemetry/mavlink.h"
#include "egoexo/telemetry/mavlink_json.h"
#include "egoexo/telemetry/telemetry_log.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace egoexo::telemetry;
  TelemetryLog log;
  MavlinkParser datagram(0);
  double t_s = 1.7e9;
  for (const auto& frame : datagram.FeedDatagram(data, size)) {
    // The payload is always the message's full length, whatever the wire said.
    const auto info = MessageInfo(frame.msgid);
    if (!info || frame.payload.size() != info->length) __builtin_trap();
    if (const auto message = Decode(frame)) log.Add(t_s += 0.01, *message);
  }
  MavlinkParser stream(1);
  size_t piece = 1 + (size ? data[0] % 64 : 0);
  for (size_t at = 0; at < size; at += piece) stream.Feed(data + at, std::min(piece, size - at));
  MavlinkParser record(1);
  if (const auto frame = record.FeedRecord(data, size)) {
    if (const auto message = Decode(*frame)) log.Add(t_s += 0.01, *message);
  }
  // The same bytes as a mavlink2rest JSON text.
  if (const auto message =
          FromMavlink2Rest(std::string_view(reinterpret_cast<const char*>(data), size), 0))
    log.Add(t_s += 0.01, *message);
  (void)log.DepthAt(t_s - 0.005);
  (void)log.AttitudeAt(t_s - 0.005);
  (void)log.RangeAt(t_s - 0.005);
  return 0;
}

// Built-in seeds: one valid frame of each message, in both versions.
std::vector<std::vector<uint8_t>> FuzzSeeds() {
  using namespace egoexo::telemetry;
  std::vector<std::vector<uint8_t>> seeds;
  DistanceSensor d;
  d.current_distance_cm = 300;
  d.max_distance_cm = 3000;
  d.orientation = 25;
  for (int version : {1, 2}) {
    seeds.push_back(
        EncodeFrame(kAttitude, Payload(Attitude{1, 0.1f, 0.2f, 0.3f}), 1, 1, 0, version));
    seeds.push_back(EncodeFrame(kDistanceSensor, Payload(d), 1, 194, 1, version));
    seeds.push_back(EncodeFrame(kGlobalPositionInt, Payload(GlobalPositionInt{1, -2500, 9000}), 1,
                                1, 2, version));
    seeds.push_back(EncodeFrame(kScaledPressure2, Payload(ScaledPressure{2, 1, 1200.0f, 1500}), 1,
                                1, 3, version));
    seeds.push_back(
        EncodeFrame(kHeartbeat, Payload(Heartbeat{0, 12, 3, 0, 4}), 255, 190, 4, version));
  }
  for (
      const char* text :
      {R"({"header":{"system_id":1,"component_id":1,"sequence":7},"message":{"type":"ATTITUDE","roll":0.1,"pitch":-0.1,"yaw":1.5}})",
       R"({"header":{"system_id":1},"message":{"type":"DISTANCE_SENSOR","min_distance":20,"max_distance":5000,"current_distance":412,"orientation":{"type":"MAV_SENSOR_ROTATION_PITCH_270"}}})"})
    seeds.emplace_back(text, text + std::strlen(text));
  return seeds;
}
