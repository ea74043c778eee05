// The telemetry file formats: .tlog (read and write) and CSV (read and write).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "egoexo/common/error.h"
#include "egoexo/telemetry/attitude.h"
#include "egoexo/telemetry/telemetry_log.h"

namespace egoexo::telemetry {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;
// A tlog record's time: UNIX µs. Times before 2000 or after 2100 are not a real log's clock.
constexpr uint64_t kYear2000_us = 946684800ull * 1000000ull;
constexpr uint64_t kYear2100_us = 4102444800ull * 1000000ull;

std::string ReadWhole(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(std::string(what) + " '" + path + "' cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

uint64_t BigEndian64(const uint8_t* b) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | b[i];
  return v;
}

// The length of the MAVLink frame at b (at most `left` bytes), or 0 when it is not one.
size_t FrameLength(const uint8_t* b, size_t left) {
  if (left < 2) return 0;
  if (b[0] == 0xFE) return 6 + b[1] + 2;
  if (b[0] == 0xFD) return left < 3 ? 0 : 10 + b[1] + 2 + ((b[2] & 0x01) ? 13 : 0);
  return 0;
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream s(line);
  while (std::getline(s, cell, ',')) {
    const auto a = cell.find_first_not_of(" \t\r");
    const auto b = cell.find_last_not_of(" \t\r");
    cells.push_back(a == std::string::npos ? "" : cell.substr(a, b - a + 1));
  }
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

}  // namespace

TelemetryLog ReadTlog(const std::string& path, uint8_t sysid, const TelemetryLogOptions& options,
                      MavlinkStats* stats_out) {
  options.Check();
  const std::string bytes = ReadWhole(path, "telemetry log");
  const auto* data = reinterpret_cast<const uint8_t*>(bytes.data());
  TelemetryLog log(options);
  MavlinkParser parser(sysid);
  size_t at = 0, records = 0, resyncs = 0;
  while (at + 8 < bytes.size()) {
    const uint64_t t_us = BigEndian64(data + at);
    const size_t length = FrameLength(data + at + 8, bytes.size() - at - 8);
    if (t_us < kYear2000_us || t_us > kYear2100_us || length == 0) {
      // Not at a record: a damaged log. Find the next byte that starts one.
      ++resyncs;
      ++at;
      continue;
    }
    const size_t frame_bytes = std::min(length, bytes.size() - at - 8);
    ++records;
    if (const auto frame = parser.FeedRecord(data + at + 8, frame_bytes)) {
      if (const auto message = Decode(*frame)) log.Add(t_us * 1e-6, *message);
    }
    at += 8 + frame_bytes;
  }
  if (stats_out) *stats_out = parser.stats();
  if (records == 0) {
    throw InputError("telemetry log '" + path +
                     "' holds no tlog record (8-byte big-endian UNIX time in µs, then one MAVLink "
                     "frame)");
  }
  if (log.empty()) {
    throw InputError("telemetry log '" + path + "': " + std::to_string(records) +
                     " records, but no depth, attitude or altimeter message from system " +
                     std::to_string(sysid) + " (" + parser.stats().Describe() +
                     "); is the vehicle another system id?");
  }
  if (resyncs > 0) {
    std::fprintf(stderr, "egoexo: telemetry log '%s': %zu bytes outside any record skipped\n",
                 path.c_str(), resyncs);
  }
  return log;
}

TelemetryLog ReadTelemetryCsv(const std::string& path, const TelemetryLogOptions& options) {
  options.Check();
  std::ifstream in(path);
  if (!in) throw InputError("telemetry CSV '" + path + "' cannot be read");
  static const std::array<const char*, 6> kColumns = {"t_s",       "depth_m", "roll_deg",
                                                      "pitch_deg", "yaw_deg", "altitude_m"};
  std::string line;
  if (!std::getline(in, line)) throw InputError("telemetry CSV '" + path + "' is empty");
  const auto header = SplitCsv(line);
  std::array<int, 6> column;
  column.fill(-1);
  for (size_t i = 0; i < header.size(); ++i) {
    const auto it = std::find(kColumns.begin(), kColumns.end(), header[i]);
    if (it == kColumns.end()) {
      throw InputError("telemetry CSV '" + path + "' line 1: unknown column '" + header[i] +
                       "' (the columns are t_s, depth_m, roll_deg, pitch_deg, yaw_deg, "
                       "altitude_m)");
    }
    const auto k = it - kColumns.begin();
    if (column[k] >= 0)
      throw InputError("telemetry CSV '" + path + "' line 1: column '" + header[i] + "' twice");
    column[k] = static_cast<int>(i);
  }
  if (column[0] < 0) throw InputError("telemetry CSV '" + path + "' line 1: no t_s column");
  const bool any_angle = column[2] >= 0 || column[3] >= 0 || column[4] >= 0;
  if (any_angle && (column[2] < 0 || column[3] < 0 || column[4] < 0)) {
    throw InputError("telemetry CSV '" + path +
                     "' line 1: roll_deg, pitch_deg and yaw_deg come together");
  }
  TelemetryLog log(options);
  int line_no = 1;
  double last_t = -INFINITY;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cells = SplitCsv(line);
    const auto where = [&](int k) {
      return "telemetry CSV '" + path + "' line " + std::to_string(line_no) + ", column " +
             kColumns[k];
    };
    if (cells.size() != header.size()) {
      throw InputError("telemetry CSV '" + path + "' line " + std::to_string(line_no) + ": " +
                       std::to_string(cells.size()) + " cells, the header has " +
                       std::to_string(header.size()));
    }
    std::array<std::optional<double>, 6> v;
    for (int k = 0; k < 6; ++k) {
      if (column[k] < 0 || cells[column[k]].empty()) continue;
      char* end = nullptr;
      const std::string& text = cells[column[k]];
      const double x = std::strtod(text.c_str(), &end);
      if (end != text.c_str() + text.size() || !std::isfinite(x))
        throw InputError(where(k) + ": '" + text + "' is not a number");
      v[k] = x;
    }
    if (!v[0]) throw InputError(where(0) + ": empty (every row needs its time)");
    if (!(*v[0] > last_t)) throw InputError(where(0) + ": times must increase");
    last_t = *v[0];
    if (v[1]) log.AddDepth(*v[0], *v[1]);
    if (v[2] || v[3] || v[4]) {
      if (!v[2] || !v[3] || !v[4]) throw InputError(where(2) + ": give all three angles or none");
      log.AddAttitude(*v[0], *v[2] / kDegPerRad, *v[3] / kDegPerRad, *v[4] / kDegPerRad);
    }
    if (column[5] >= 0) log.AddRange(*v[0], v[5] ? *v[5] : NAN);
  }
  if (log.empty()) throw InputError("telemetry CSV '" + path + "' has no samples");
  return log;
}

TelemetryLog ReadTelemetryFile(const std::string& path, uint8_t sysid,
                               const TelemetryLogOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("telemetry file '" + path + "' cannot be read");
  char head[3] = {0, 0, 0};
  in.read(head, 3);
  if (std::strncmp(head, "t_s", 3) == 0) return ReadTelemetryCsv(path, options);
  return ReadTlog(path, sysid, options);
}

std::string TelemetryCsv(const std::vector<TelemetryRow>& rows) {
  std::string out = "t_s,depth_m,roll_deg,pitch_deg,yaw_deg,altitude_m\n";
  char line[256];
  const auto cell = [](const std::optional<double>& v) {
    char text[32] = "";
    if (v) std::snprintf(text, sizeof(text), "%.4f", *v);
    return std::string(text);
  };
  for (const auto& r : rows) {
    std::optional<double> roll, pitch, yaw;
    if (r.rpy_rad) {
      roll = (*r.rpy_rad)[0] * kDegPerRad;
      pitch = (*r.rpy_rad)[1] * kDegPerRad;
      yaw = (*r.rpy_rad)[2] * kDegPerRad;
    }
    std::snprintf(line, sizeof(line), "%.6f,%s,%s,%s,%s,%s\n", r.t_s, cell(r.depth_m).c_str(),
                  cell(roll).c_str(), cell(pitch).c_str(), cell(yaw).c_str(),
                  cell(r.altitude_m).c_str());
    out += line;
  }
  return out;
}

std::vector<uint8_t> TelemetryTlog(const std::vector<TelemetryRow>& rows) {
  std::vector<uint8_t> out;
  uint8_t seq = 0;
  double next_heartbeat_s = -INFINITY;
  const auto record = [&](double t_s, uint32_t msgid, const std::vector<uint8_t>& payload) {
    const uint64_t t_us = static_cast<uint64_t>(std::llround(t_s * 1e6));
    for (int i = 7; i >= 0; --i) out.push_back(static_cast<uint8_t>(t_us >> (8 * i)));
    const auto frame = EncodeFrame(msgid, payload, /*sysid=*/1, /*compid=*/1, seq++);
    out.insert(out.end(), frame.begin(), frame.end());
  };
  for (const auto& r : rows) {
    const uint32_t boot_ms = static_cast<uint32_t>(std::llround(r.t_s * 1e3));
    if (r.t_s >= next_heartbeat_s) {
      // MAV_TYPE_SUBMARINE (12), MAV_AUTOPILOT_ARDUPILOTMEGA (3).
      record(r.t_s, kHeartbeat, Payload(Heartbeat{0, 12, 3, 0, 4}));
      next_heartbeat_s = r.t_s + 1.0;
    }
    if (r.rpy_rad) {
      record(r.t_s, kAttitude,
             Payload(Attitude{boot_ms, static_cast<float>((*r.rpy_rad)[0]),
                              static_cast<float>((*r.rpy_rad)[1]),
                              static_cast<float>((*r.rpy_rad)[2])}));
    }
    if (r.depth_m) {
      GlobalPositionInt g;
      g.time_boot_ms = boot_ms;
      g.relative_alt_mm = static_cast<int32_t>(std::llround(-*r.depth_m * 1e3));
      g.hdg_cdeg = 65535;
      record(r.t_s, kGlobalPositionInt, Payload(g));
    }
    DistanceSensor d;
    d.time_boot_ms = boot_ms;
    d.min_distance_cm = 30;
    d.max_distance_cm = 3000;
    d.orientation = 25;
    d.current_distance_cm =
        r.altitude_m
            ? static_cast<uint16_t>(std::clamp(std::lround(*r.altitude_m * 100), 0L, 65535L))
            : 0;
    record(r.t_s, kDistanceSensor, Payload(d));
  }
  return out;
}

}  // namespace egoexo::telemetry
