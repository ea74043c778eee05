#include "session_table.h"

#include <gtest/gtest.h>

#include <set>

#include "egoexo/common/time.h"

namespace egoexo::server {
namespace {

proto::View OrbitView(uint32_t seq, int max_fps = 30) {
  proto::View v;
  v.seq = seq;
  v.max_fps = max_fps;
  return v;
}

TEST(SessionTable, RendersOnViewOrSceneChangeOnlyWhenTheSlotIsFree) {
  WakeSignal wake;
  SessionTable table(&wake);
  const uint64_t id = table.Add();
  double next_due = 0;
  EXPECT_TRUE(table.CollectDue({1, 0}, 0.0, &next_due).empty());  // no view yet
  table.SetView(id, OrbitView(1), 0);
  auto jobs = table.CollectDue({1, 0}, 0.0, &next_due);
  ASSERT_EQ(jobs.size(), 1u);
  EXPECT_EQ(jobs[0].view.seq, 1u);
  // Until delivered, and while the frame waits to be sent, nothing more is rendered.
  EXPECT_TRUE(table.CollectDue({2, 0}, 1.0, &next_due).empty());
  table.Deliver(id, std::make_shared<EncodedFrame>(), 1, 0);
  EXPECT_TRUE(table.CollectDue({2, 0}, 1.0, &next_due).empty());
  const auto frame = table.TakeFrame(id);
  ASSERT_TRUE(frame.has_value());
  EXPECT_EQ(frame->frame_number, 1u);
  // Same view, same scene: nothing to do. New scene version: render again.
  EXPECT_TRUE(table.CollectDue({1, 0}, 1.0, &next_due).empty());
  EXPECT_EQ(table.CollectDue({2, 0}, 1.0, &next_due).size(), 1u);
}

TEST(SessionTable, PacesEachSessionToItsMaxFps) {
  WakeSignal wake;
  SessionTable table(&wake);
  const uint64_t id = table.Add();
  table.SetView(id, OrbitView(1, /*max_fps=*/10), 0);
  double next_due = 0;
  ASSERT_EQ(table.CollectDue({1, 0}, 100.0, &next_due).size(), 1u);
  table.Deliver(id, std::make_shared<EncodedFrame>(), 1, 0);
  table.TakeFrame(id);
  EXPECT_TRUE(table.CollectDue({2, 0}, 100.02, &next_due).empty());
  EXPECT_GT(next_due, 100.02);
  EXPECT_LE(next_due, 100.1 + 1e-9);
  EXPECT_EQ(table.CollectDue({2, 0}, 100.1, &next_due).size(), 1u);
}

TEST(SessionTable, FramesForDepartedSessionsAreDropped) {
  WakeSignal wake;
  SessionTable table(&wake);
  const uint64_t id = table.Add();
  table.SetView(id, OrbitView(1), 0);
  double next_due = 0;
  ASSERT_EQ(table.CollectDue({1, 0}, 0.0, &next_due).size(), 1u);
  table.Remove(id);
  table.Deliver(id, std::make_shared<EncodedFrame>(), 1, 0);
  EXPECT_FALSE(table.TakeFrame(id).has_value());
  EXPECT_EQ(table.size(), 0u);
}

}  // namespace
}  // namespace egoexo::server

namespace egoexo::server {
namespace {

TEST(SessionTable, EgoViewsFollowTheCameraFrameNotTheScene) {
  WakeSignal wake;
  SessionTable table(&wake);
  const uint64_t id = table.Add();
  proto::View ego = OrbitView(1);
  ego.mode = proto::ViewMode::kEgo;
  table.SetView(id, ego, 0);
  double next_due = 0;
  EXPECT_TRUE(table.CollectDue({5, 0}, 0.0, &next_due).empty());  // no camera frame yet
  ASSERT_EQ(table.CollectDue({5, 1}, 0.0, &next_due).size(), 1u);
  table.Deliver(id, std::make_shared<EncodedFrame>(), 1, 0);
  table.TakeFrame(id);
  EXPECT_TRUE(table.CollectDue({6, 1}, 1.0, &next_due).empty());  // scene moved, same camera frame
  EXPECT_EQ(table.CollectDue({6, 2}, 1.0, &next_due).size(), 1u);
}

TEST(SessionTable, PilotsFirstThenObserversLongestWithoutAFrameAndPostponedJobsComeBack) {
  WakeSignal wake;
  SessionTable table(&wake);
  const uint64_t a = table.Add(), b = table.Add(), pilot = table.Add();
  table.SetRole(pilot, proto::Role::kPilot);
  for (uint64_t id : {a, b, pilot}) table.SetView(id, OrbitView(1), 0);
  double next_due = 0;
  auto jobs = table.CollectDue({1, 0}, 0.0, &next_due);
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(jobs[0].session_id, pilot);  // added last, rendered first
  EXPECT_EQ(jobs[1].session_id, a);
  // `a` gets its frame; `b` is postponed (the observers' budget ran out): due again at once.
  table.Deliver(pilot, std::make_shared<EncodedFrame>(), 1, 0);
  table.Deliver(a, std::make_shared<EncodedFrame>(), 1, 0);
  table.Postpone(jobs[2]);
  table.TakeFrame(pilot);
  table.TakeFrame(a);
  jobs = table.CollectDue({2, 0}, 1.0, &next_due);
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(jobs[0].session_id, pilot);
  EXPECT_EQ(jobs[1].session_id, b);  // it has waited longest: before `a` now
  EXPECT_EQ(jobs[2].session_id, a);
}

TEST(SessionTable, ARolesDistinctCamerasAreCappedSharedOnesAndEgoAndFollowAreFree) {
  WakeSignal wake;
  SessionTable table(&wake);
  const uint64_t a = table.Add(), b = table.Add(), c = table.Add(), pilot = table.Add();
  table.SetRole(pilot, proto::Role::kPilot);
  auto at_yaw = [](double yaw_deg) {
    proto::View v = OrbitView(1);
    v.yaw_deg = yaw_deg;
    return v;
  };
  constexpr int kCap = 2;
  EXPECT_TRUE(table.SetView(a, at_yaw(10), 0, kCap));
  EXPECT_TRUE(table.SetView(b, at_yaw(20), 0, kCap));
  EXPECT_TRUE(table.SetView(pilot, at_yaw(40), 0));     // other roles do not count
  EXPECT_FALSE(table.SetView(c, at_yaw(30), 0, kCap));  // a third camera
  EXPECT_TRUE(table.SetView(c, at_yaw(20), 0, kCap));   // b's: one render serves both
  EXPECT_TRUE(table.SetView(c, at_yaw(40), 0, kCap));   // the pilot's: rendered anyway
  // A camera differs in anything drawn: the size is another image.
  proto::View wide = at_yaw(10);
  wide.width = 800;
  EXPECT_FALSE(table.SetView(c, wide, 0, kCap));
  // The refused view was not taken: c still shares the pilot's camera.
  double next_due = 0;
  for (const RenderJob& job : table.CollectDue({1, 1, 1}, 0.0, &next_due)) {
    if (job.session_id == c) {
      EXPECT_EQ(job.view.yaw_deg, 40);
    }
  }
  // A holder moves its own camera freely; ego and follow views take none.
  EXPECT_TRUE(table.SetView(a, at_yaw(15), 0, kCap));
  proto::View ego, follow;
  ego.mode = proto::ViewMode::kEgo;
  follow.mode = proto::ViewMode::kFollow;
  EXPECT_TRUE(table.SetView(c, ego, 0, kCap));
  EXPECT_TRUE(table.SetView(c, follow, 0, kCap));
  // A camera frees when its holder leaves.
  EXPECT_FALSE(table.SetView(c, at_yaw(30), 0, kCap));
  table.Remove(b);
  EXPECT_TRUE(table.SetView(c, at_yaw(30), 0, kCap));
  // No limit: any number.
  EXPECT_TRUE(table.SetView(a, at_yaw(50), 0, 0));
  EXPECT_TRUE(table.SetView(pilot, at_yaw(60), 0, 0));
}

TEST(SessionTable, ARolesBandwidthIsSharedEvenlyAndPacesItsFramesAndFollowersOthersAreFree) {
  WakeSignal wake;
  SessionTable table(&wake);
  constexpr double kObserverBytesPerS = 100000;
  table.SetRoleBandwidth(proto::Role::kObserver, kObserverBytesPerS);
  const uint64_t a = table.Add(), b = table.Add(), pilot = table.Add();
  table.SetRole(pilot, proto::Role::kPilot);
  table.SetView(a, OrbitView(1, /*max_fps=*/60), 0);
  table.SetView(b, OrbitView(1, 60), 0);
  table.SetView(pilot, OrbitView(1, 60), 0);
  // 50,000 bytes on the wire (header and JPEG): two observers share 100 kB/s, so each waits 1 s.
  auto frame = std::make_shared<EncodedFrame>();
  frame->jpeg.resize(50000 - proto::kFrameHeaderBytes);
  double next_due = 0;
  const double t0 = SteadySeconds();
  ASSERT_EQ(table.CollectDue({1, 0}, t0, &next_due).size(), 3u);
  for (const uint64_t id : {a, b, pilot}) {
    table.Deliver(id, frame, 1, 0);
    table.TakeFrame(id);
  }
  auto due_ids = [&](double now_s) {
    std::set<uint64_t> ids;
    for (const RenderJob& job : table.CollectDue({2, 0}, now_s, &next_due))
      ids.insert(job.session_id);
    return ids;
  };
  // Half a second later only the pilot (no limit) is due again; the observers at 1 s.
  EXPECT_EQ(due_ids(t0 + 0.5), std::set<uint64_t>{pilot});
  EXPECT_GT(next_due, t0 + 0.99);
  EXPECT_LT(next_due, SteadySeconds() + 1.01);
  const auto later = due_ids(SteadySeconds() + 1.01);
  EXPECT_EQ(later, (std::set<uint64_t>{a, b}));
  // A follower is an observer with a view too: three share it now, and one frame of the pilot's
  // holds its next one back 1.5 s.
  const uint64_t c = table.Add();
  proto::View follow = OrbitView(1, 60);
  follow.mode = proto::ViewMode::kFollow;
  table.SetView(c, follow, 0);
  table.Deliver(pilot, frame, 1, 0);
  table.TakeFrame(pilot);
  EXPECT_TRUE(table.TakeFrame(c).has_value());
  ASSERT_EQ(table.CollectDue({3, 0}, SteadySeconds() + 1.0, &next_due).size(), 1u);  // the pilot
  table.Deliver(pilot, frame, 1, 0);
  EXPECT_FALSE(table.TakeFrame(c).has_value());  // within c's 1.5 s
}

}  // namespace
}  // namespace egoexo::server
