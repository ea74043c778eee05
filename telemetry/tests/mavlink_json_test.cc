#include "egoexo/telemetry/mavlink_json.h"

#include <gtest/gtest.h>

#include <variant>

namespace egoexo::telemetry {
namespace {

TEST(Mavlink2Rest, DecodesTheMessagesItUses) {
  const auto a = FromMavlink2Rest(
      R"({"header":{"system_id":1,"component_id":1,"sequence":7},"message":{"type":"ATTITUDE","time_boot_ms":6185568,"roll":0.0042,"pitch":-0.1,"yaw":-1.556,"rollspeed":0,"pitchspeed":0,"yawspeed":0}})",
      1);
  ASSERT_TRUE(a);
  EXPECT_FLOAT_EQ(std::get<Attitude>(*a).yaw_rad, -1.556f);
  const auto d = FromMavlink2Rest(
      R"({"header":{"system_id":1,"component_id":194,"sequence":0},"message":{"type":"DISTANCE_SENSOR","time_boot_ms":1,"min_distance":20,"max_distance":5000,"current_distance":412,"mavtype":{"type":"MAV_DISTANCE_SENSOR_ULTRASOUND"},"id":1,"orientation":{"type":"MAV_SENSOR_ROTATION_PITCH_270"},"covariance":255}})",
      1);
  ASSERT_TRUE(d);
  EXPECT_EQ(std::get<DistanceSensor>(*d).current_distance_cm, 412);
  EXPECT_EQ(std::get<DistanceSensor>(*d).orientation, 25);
  const auto g = FromMavlink2Rest(
      R"({"header":{"system_id":1,"component_id":1,"sequence":0},"message":{"type":"GLOBAL_POSITION_INT","relative_alt":-4210}})",
      0);
  ASSERT_TRUE(g);
  EXPECT_EQ(std::get<GlobalPositionInt>(*g).relative_alt_mm, -4210);
}

TEST(Mavlink2Rest, SaysWhyItTakesNothing) {
  std::string why;
  EXPECT_FALSE(FromMavlink2Rest("not json", 1, &why));
  EXPECT_EQ(why, "bad_json");
  EXPECT_FALSE(FromMavlink2Rest(
      R"({"header":{"system_id":255},"message":{"type":"ATTITUDE","roll":0,"pitch":0,"yaw":0}})", 1,
      &why));
  EXPECT_EQ(why, "other_system");
  EXPECT_FALSE(
      FromMavlink2Rest(R"({"header":{"system_id":1},"message":{"type":"HEARTBEAT"}})", 1, &why));
  EXPECT_EQ(why, "unused");
  EXPECT_FALSE(FromMavlink2Rest(
      R"({"header":{"system_id":1},"message":{"type":"ATTITUDE","roll":"x","pitch":0,"yaw":0}})", 1,
      &why));
  EXPECT_EQ(why, "bad_field");
  EXPECT_FALSE(FromMavlink2Rest(
      R"({"header":{"system_id":1},"message":{"type":"DISTANCE_SENSOR","current_distance":-5,"min_distance":0,"max_distance":1,"orientation":{"type":"X"}}})",
      1, &why));
  EXPECT_EQ(why, "bad_field");
  EXPECT_FALSE(FromMavlink2Rest(std::string(100, '[') + std::string(100, ']'), 1, &why));
  EXPECT_EQ(why, "bad_json");
}

}  // namespace
}  // namespace egoexo::telemetry
