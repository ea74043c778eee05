#include "health.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace egoexo::server {
namespace {

TEST(Health, OkWhileTheRenderLoopTurnsAndTheInputIsReported) {
  HealthInputs in;
  in.render_s_since_progress = 0.08;  // the idle loop turns every 0.1 s
  in.clients = 3;
  in.scene_version = 42;
  in.frames_sent = 1000;
  in.input_state = "no_signal";
  in.scene_s_since_change = 12.5;
  const HealthReport r = MakeHealthReport(in, 5.0);
  EXPECT_EQ(r.http_status, 200u);
  ASSERT_EQ(r.json.back(), '\n');
  const auto j = nlohmann::json::parse(r.json);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["clients"], 3);
  EXPECT_EQ(j["scene_version"], 42);
  EXPECT_EQ(j["input_state"], "no_signal");  // a stopped input is reported, not a failure
  EXPECT_DOUBLE_EQ(j["scene_s_since_change"].get<double>(), 12.5);
  EXPECT_FALSE(j.contains("problem"));
}

TEST(Health, A503AndTheProblemOnceTheRenderLoopHasBeenSilentTooLong) {
  HealthInputs in;
  in.render_s_since_progress = 5.0;  // at the limit: not yet
  EXPECT_EQ(MakeHealthReport(in, 5.0).http_status, 200u);
  in.render_s_since_progress = 7.9;
  const HealthReport r = MakeHealthReport(in, 5.0);
  EXPECT_EQ(r.http_status, 503u);
  const auto j = nlohmann::json::parse(r.json);
  EXPECT_EQ(j["status"], "stalled");
  EXPECT_EQ(j["problem"], "the render thread has made no progress for 7 s: every view is frozen");
  EXPECT_EQ(j["input_state"], "no_scene");
  EXPECT_EQ(j["scene_s_since_change"], -1);
}

}  // namespace
}  // namespace egoexo::server
