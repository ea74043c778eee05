#include "egoexo/telemetry/telemetry_log.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "egoexo/common/error.h"
#include "egoexo/telemetry/attitude.h"

namespace egoexo::telemetry {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;

std::string TempFile(const std::string& name, const std::string& text) {
  const fs::path path = fs::temp_directory_path() / ("egoexo_telemetry_" + name);
  std::ofstream(path, std::ios::binary) << text;
  return path.string();
}

std::string DataDir() {
  const char* src = std::getenv("EGOEXO_SOURCE_DIR");
  return std::string(src ? src : ".") + "/../shared/data/ardusub-tlog";
}

// Expects an InputError whose message contains `part`.
template <typename F>
void ExpectInputError(F f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one containing '" << part << "'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(Attitude, ArduSubAnglesInTheSceneFrames) {
  // Yaw 0 faces north: ENU +y. Yaw 90° faces east: ENU +x.
  EXPECT_TRUE((R_world_body_FromNedEuler(0, 0, 0) * Eigen::Vector3d::UnitX())
                  .isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  EXPECT_TRUE((R_world_body_FromNedEuler(0, 0, 90 * kDeg) * Eigen::Vector3d::UnitX())
                  .isApprox(Eigen::Vector3d::UnitX(), 1e-12));
  // Pitch up raises the nose; roll right (starboard down) raises the left side (FLU +y).
  EXPECT_GT((R_world_body_FromNedEuler(0, 10 * kDeg, 0) * Eigen::Vector3d::UnitX()).z(), 0.17);
  EXPECT_GT((R_world_body_FromNedEuler(10 * kDeg, 0, 0) * Eigen::Vector3d::UnitY()).z(), 0.17);
  // Level: body up is world up.
  EXPECT_TRUE((R_world_body_FromNedEuler(0, 0, 1.0) * Eigen::Vector3d::UnitZ())
                  .isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
  const auto e = NedEulerFromR_world_body(R_world_body_FromNedEuler(0.3, -0.4, 2.5));
  EXPECT_NEAR(e.roll_rad, 0.3, 1e-12);
  EXPECT_NEAR(e.pitch_rad, -0.4, 1e-12);
  EXPECT_NEAR(e.yaw_rad, 2.5, 1e-12);
}

TEST(TelemetryLog, InterpolatesWithinGapsOnly) {
  TelemetryLogOptions options;
  options.max_gap_s = 1.0;
  TelemetryLog log(options);
  log.AddDepth(10.0, 2.0);
  log.AddDepth(10.5, 3.0);
  log.AddDepth(13.0, 4.0);  // after a 2.5 s gap
  EXPECT_NEAR(*log.DepthAt(10.25), 2.5, 1e-12);
  EXPECT_FALSE(log.DepthAt(11.0));  // inside the gap
  EXPECT_FALSE(log.DepthAt(9.0));   // before the first sample
  EXPECT_FALSE(log.DepthAt(14.0));  // the telemetry stopped
  log.AddDepth(12.0, 9.0);          // out of order: dropped
  EXPECT_EQ(log.depth_samples(), 3u);

  log.AddAttitude(10.0, 0, 0, 0);
  log.AddAttitude(10.1, 0, 0, 20 * kDeg);
  const auto q = log.AttitudeAt(10.05);
  ASSERT_TRUE(q);
  EXPECT_NEAR(NedEulerFromR_world_body(q->toRotationMatrix()).yaw_rad, 10 * kDeg, 1e-9);

  log.AddRange(10.0, 4.0);
  log.AddRange(10.1, 4.2);
  log.AddRange(10.2, NAN);   // no echo
  log.AddRange(10.3, 40.0);  // beyond the sonar's range: no echo either
  EXPECT_NEAR(*log.RangeAt(10.05), 4.1, 1e-12);
  EXPECT_FALSE(log.RangeAt(10.15));
  EXPECT_FALSE(log.RangeAt(10.25));
}

TEST(TelemetryLog, TheSimulatorsFormatsReadBack) {
  std::vector<TelemetryRow> rows;
  const double t0 = 1.7e9;  // a UNIX time, as in a real tlog
  for (int i = 0; i < 50; ++i) {
    TelemetryRow r;
    r.t_s = t0 + 0.1 * i;
    r.depth_m = 5.0 + 0.01 * i;
    r.rpy_rad = Eigen::Vector3d(0.01 * i, -0.02, 1.0 + 0.001 * i);
    if (i % 5 != 0) r.altitude_m = 3.0 - 0.01 * i;
    rows.push_back(r);
  }
  const auto tlog_path = TempFile("sim.tlog", [&] {
    const auto bytes = TelemetryTlog(rows);
    return std::string(bytes.begin(), bytes.end());
  }());
  const auto csv_path = TempFile("sim.csv", TelemetryCsv(rows));
  MavlinkStats stats;
  const auto tlog = ReadTlog(tlog_path, 1, {}, &stats);
  const auto csv = ReadTelemetryFile(csv_path, 1, {});
  EXPECT_EQ(stats.crc_failed, 0u);
  EXPECT_EQ(stats.by_id.at(kAttitude), 50u);
  for (const TelemetryLog* log : {&tlog, &csv}) {
    EXPECT_EQ(log->attitude_samples(), 50u);
    EXPECT_NEAR(*log->DepthAt(t0 + 1.05), 5.105, 1e-3);
    EXPECT_NEAR(*log->RangeAt(t0 + 1.15), 3.0 - 0.115, 0.006);  // cm on the wire
    EXPECT_FALSE(log->RangeAt(t0 + 0.95));                      // next to a dropout
    const auto e = NedEulerFromR_world_body(log->AttitudeAt(t0 + 2.0)->toRotationMatrix());
    EXPECT_NEAR(e.roll_rad, 0.2, 1e-5);
    EXPECT_NEAR(e.yaw_rad, 1.02, 1e-5);
  }
  EXPECT_EQ(tlog.depth_source(), DepthSource::kGlobalPosition);
}

TEST(TelemetryLog, BadCsvsAreNamed) {
  ExpectInputError([] { ReadTelemetryCsv(TempFile("a.csv", "t_s,depth_m,speed\n"), {}); },
                   "unknown column 'speed'");
  ExpectInputError([] { ReadTelemetryCsv(TempFile("b.csv", "depth_m\n1\n"), {}); }, "no t_s");
  ExpectInputError(
      [] { ReadTelemetryCsv(TempFile("c.csv", "t_s,depth_m,altitude_m\n0,1,2\n1,1\n"), {}); },
      "line 3: 2 cells, the header has 3");
  ExpectInputError([] { ReadTelemetryCsv(TempFile("d.csv", "t_s,depth_m\n0,deep\n"), {}); },
                   "line 2, column depth_m: 'deep' is not a number");
  ExpectInputError([] { ReadTelemetryCsv(TempFile("e.csv", "t_s,roll_deg\n0,1\n"), {}); },
                   "come together");
  ExpectInputError([] { ReadTelemetryCsv(TempFile("f.csv", "t_s,depth_m\n1,1\n0,1\n"), {}); },
                   "times must increase");
  ExpectInputError([] { ReadTelemetryCsv(TempFile("g.csv", "t_s,depth_m\n"), {}); }, "no samples");
  // Empty cells are allowed.
  const auto log = ReadTelemetryCsv(
      TempFile("h.csv", "t_s,depth_m,roll_deg,pitch_deg,yaw_deg,altitude_m\n0,1,,,,\n1,,1,2,3,\n"),
      {});
  EXPECT_EQ(log.depth_samples(), 1u);
  EXPECT_EQ(log.attitude_samples(), 1u);
}

TEST(TelemetryLog, BadTlogsAreNamed) {
  ExpectInputError([] { ReadTlog("/nonexistent.tlog", 1, {}); }, "cannot be read");
  ExpectInputError([] { ReadTlog(TempFile("junk.tlog", std::string(5000, 'x')), 1, {}); },
                   "no tlog record");
  // Records of another system only.
  std::vector<TelemetryRow> rows(3);
  for (int i = 0; i < 3; ++i) {
    rows[i].t_s = 1.7e9 + i;
    rows[i].depth_m = 1;
  }
  const auto bytes = TelemetryTlog(rows);
  ExpectInputError(
      [&] { ReadTlog(TempFile("sys1.tlog", std::string(bytes.begin(), bytes.end())), 7, {}); },
      "no depth, attitude or altimeter message from system 7");
}

// The real ArduSub logs (../shared/data/ardusub-tlog, MIT): every frame of a known message
// passes its CRC (a wrong CRC_EXTRA would fail all of that message's), and the series are what
// the data's README describes. The counts are checked against an independent reader in
// tests/telemetry/tlog.test.mjs.
TEST(TelemetryLog, RealArduSubLogs) {
  for (const char* name : {"small.tlog", "static-2023-04-18.tlog"}) {
    const std::string path = DataDir() + "/" + name;
    ASSERT_TRUE(fs::exists(path)) << path << " is missing (see ../shared/data/README.md)";
    MavlinkStats stats;
    const auto log = ReadTlog(path, 1, {}, &stats);
    SCOPED_TRACE(std::string(name) + ": " + stats.Describe() + "; " + log.Describe());
    // The one known bad sender: in the static log the sonar's component (194) sends 22-byte
    // DISTANCE_SENSOR frames whose CRC was computed over the untruncated 39-byte payload (the
    // bug that log was kept for). They fail the check and are dropped; nothing else does.
    const uint64_t bad_sonar = std::string(name) == "small.tlog" ? 0u : 1949u;
    EXPECT_EQ(stats.crc_failed, bad_sonar);
    if (bad_sonar) {
      EXPECT_EQ(stats.crc_failed_by_id.at(kDistanceSensor), bad_sonar);
    }
    EXPECT_EQ(stats.truncated, 0u);
    EXPECT_EQ(stats.garbage_bytes, 0u);
    EXPECT_GT(stats.other_system, 0u);  // the ground station's own frames
    for (uint32_t id : {kHeartbeat, kAttitude, kVfrHud, kGlobalPositionInt, kScaledPressure2})
      EXPECT_GT(stats.by_id.count(id) ? stats.by_id.at(id) : 0, 10u) << "message " << id;
    const double span_s = log.end_s() - log.begin_s();
    EXPECT_GT(span_s, 250.0);
    EXPECT_GT(log.attitude_samples(), 10 * span_s);  // about 20 Hz
    const double mid = 0.5 * (log.begin_s() + log.end_s());
    ASSERT_TRUE(log.DepthAt(mid));
    EXPECT_LT(std::abs(*log.DepthAt(mid)), 1.0);  // near the surface
    ASSERT_TRUE(log.AttitudeAt(mid));
  }
}

}  // namespace
}  // namespace egoexo::telemetry
