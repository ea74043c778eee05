// egoexo-telemetry: what a telemetry file holds, as the server reads it.
//   egoexo-telemetry FILE [--sysid N] [--json] [--csv OUT]
// Prints the frames kept per message, the frames dropped and why, and the depth, attitude and
// altimeter series; --csv writes the series resampled at 10 Hz in the CSV format.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/common/flags.h"
#include "egoexo/telemetry/attitude.h"
#include "egoexo/telemetry/telemetry_log.h"

namespace {

const char kUsage[] = R"(Usage: egoexo-telemetry FILE [options]

Reads a QGroundControl/MAVProxy .tlog or a telemetry CSV as egoexo-server does, and says what
it holds: the MAVLink frames kept per message, those dropped (CRC, truncated, other systems,
unknown messages), and the depth, attitude and altimeter series.

  --sysid N    the vehicle's MAVLink system id (default 1; 0 = any system)
  --json       print a JSON object instead of text
  --csv OUT    write the series at 10 Hz as t_s,depth_m,roll_deg,pitch_deg,yaw_deg,altitude_m
)";

int Run(int argc, char** argv) {
  int sysid = 1;
  bool json = false;
  std::string csv;
  std::vector<std::string> files;
  egoexo::FlagTable()
      .Help(kUsage)
      .Int("--sysid", &sysid, 0, 255)
      .Set("--json", &json)
      .Text("--csv", &csv)
      .Parse(argc, argv, &files);
  if (files.size() != 1) throw egoexo::InputError("give one telemetry FILE (see --help)");
  const std::string& path = files[0];
  egoexo::telemetry::TelemetryLogOptions options;
  egoexo::telemetry::MavlinkStats stats;
  std::ifstream probe(path);
  std::string head(3, '\0');
  probe.read(head.data(), 3);
  const bool is_csv = head == "t_s";
  const auto log =
      is_csv ? egoexo::telemetry::ReadTelemetryCsv(path, options)
             : egoexo::telemetry::ReadTlog(path, static_cast<uint8_t>(sysid), options, &stats);
  if (json) {
    nlohmann::json j;
    j["format"] = is_csv ? "csv" : "tlog";
    nlohmann::json by_id = nlohmann::json::object();
    for (const auto& [id, n] : stats.by_id) by_id[std::to_string(id)] = n;
    j["frames"] = stats.frames;
    j["by_id"] = by_id;
    j["dropped"] = {{"crc_failed", stats.crc_failed},     {"truncated", stats.truncated},
                    {"too_long", stats.too_long},         {"unknown_id", stats.unknown_id},
                    {"other_system", stats.other_system}, {"garbage_bytes", stats.garbage_bytes}};
    j["depth_samples"] = log.depth_samples();
    j["attitude_samples"] = log.attitude_samples();
    j["range_samples"] = log.range_samples();
    j["begin_s"] = log.begin_s();
    j["end_s"] = log.end_s();
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("%s: %s\n", path.c_str(), log.Describe().c_str());
    if (!is_csv) {
      std::printf("MAVLink: %s\n", stats.Describe().c_str());
      for (const auto& [id, n] : stats.by_id) {
        const auto info = egoexo::telemetry::MessageInfo(id);
        std::printf("  %-20s %8llu\n", info ? info->name : "?", static_cast<unsigned long long>(n));
      }
    }
  }
  if (!csv.empty()) {
    std::vector<egoexo::telemetry::TelemetryRow> rows;
    for (double t = std::ceil(log.begin_s() * 10) / 10; t <= log.end_s(); t += 0.1) {
      egoexo::telemetry::TelemetryRow row;
      row.t_s = t;
      row.depth_m = log.DepthAt(t);
      if (const auto q = log.AttitudeAt(t)) {
        const auto e = egoexo::telemetry::NedEulerFromR_world_body(q->toRotationMatrix());
        row.rpy_rad = Eigen::Vector3d(e.roll_rad, e.pitch_rad, e.yaw_rad);
      }
      row.altitude_m = log.RangeAt(t);
      rows.push_back(row);
    }
    std::ofstream out(csv);
    out << egoexo::telemetry::TelemetryCsv(rows);
    if (!out) throw egoexo::InputError("cannot write '" + csv + "'");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return egoexo::ToolMain("egoexo-telemetry", [&] { return Run(argc, argv); });
}
