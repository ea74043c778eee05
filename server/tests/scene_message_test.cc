// The scene message's instruments and alarm (issue 23) against known attitudes and altitudes.
#include "scene_message.h"

#include <gtest/gtest.h>

#include <cmath>

namespace egoexo::server {
namespace {

constexpr double kDeg = M_PI / 180;

// An FLU body with a heading (about world z from world x, counter-clockwise), a pitch (nose up +)
// and a roll (right side down +): R = Rz(heading) Ry(-pitch) Rx(roll).
Isometry3 Body(double heading_deg, double pitch_deg, double roll_deg) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = (Eigen::AngleAxisd(heading_deg * kDeg, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(-pitch_deg * kDeg, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll_deg * kDeg, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return T;
}

TEST(SceneMessage, CompassPitchAndRollOfKnownAttitudes) {
  struct Case {
    double heading, pitch, roll, compass;
  };
  // Heading 90 (world y, north when the world is compass-aligned) is compass 0; world x (east)
  // is compass 90; heading -90 (south) is 180.
  for (const Case& c : {Case{90, 0, 0, 0}, Case{0, 10, -5, 90}, Case{-90, -20, 15, 180},
                        Case{180, 45, 30, 270}, Case{100, -60, 0, 350}}) {
    SceneState state;
    state.T_world_body = Body(c.heading, c.pitch, c.roll);
    const proto::SceneSummary s = SummarizeScene(state, 0, {});
    EXPECT_NEAR(s.rov_compass_deg, c.compass, 1e-9) << c.heading;
    EXPECT_NEAR(s.rov_pitch_deg, c.pitch, 1e-9) << c.heading;
    EXPECT_NEAR(s.rov_roll_deg, c.roll, 1e-9) << c.heading;
    EXPECT_GE(s.rov_compass_deg, 0);
    EXPECT_LT(s.rov_compass_deg, 360);
    EXPECT_EQ(s.heading_reference, "map");
  }
  SceneState north;
  north.heading_north = true;
  EXPECT_EQ(SummarizeScene(north, 0, {}).heading_reference, "north");
}

TEST(SceneMessage, TheClearanceAlarmIsInMetresOnly) {
  SceneState state;
  state.altitude_m = 0.4;
  EXPECT_TRUE(SummarizeScene(state, 0, {}, 0.5).alarm.clearance);  // the truth: metres
  EXPECT_FALSE(SummarizeScene(state, 0, {}, 0.3).alarm.clearance);
  // SLAM without a scale: 0.4 SLAM units is no distance.
  proto::SceneSummary::Scale none;
  none.source = "none";
  state.scale = none;
  EXPECT_FALSE(SummarizeScene(state, 0, {}, 0.5).alarm.clearance);
  proto::SceneSummary::Scale altimeter;
  altimeter.source = "altimeter";
  state.scale = altimeter;
  const proto::SceneSummary s = SummarizeScene(state, 0, {}, 0.5);
  EXPECT_TRUE(s.alarm.clearance);
  EXPECT_TRUE(s.alarm.active());
  EXPECT_EQ(s.alarm.camera, "unknown");  // no camera frame yet
  state.altitude_m = NAN;
  EXPECT_FALSE(SummarizeScene(state, 0, {}, 0.5).alarm.clearance);
}

}  // namespace
}  // namespace egoexo::server
