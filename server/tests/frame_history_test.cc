#include "frame_history.h"

#include <gtest/gtest.h>

#include "egoexo/common/error.h"

namespace egoexo::server {
namespace {

std::shared_ptr<const CameraFrame> FrameAt(uint64_t number, double x_m, double yaw_deg = 0,
                                           bool valid = true) {
  auto f = std::make_shared<CameraFrame>();
  f->number = number;
  f->t_s = number * 0.1;
  f->pose_valid = valid;
  f->T_world_cam.linear() =
      Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  f->T_world_cam.translation() = Eigen::Vector3d(x_m, 0, 0);
  auto jpeg = std::make_shared<EncodedFrame>();
  jpeg->jpeg.assign(1000, 0xAB);
  f->jpeg = jpeg;
  return f;
}

TEST(FrameHistory, AdmitsOnlyMovedOrTurnedFramesAndKeepsTheNewestN) {
  FrameHistoryOptions o;
  o.capacity = 3;
  std::shared_ptr<const FrameHistory> h;
  h = FrameHistory::Admit(h, FrameAt(1, 0.0), o);
  const auto same = FrameHistory::Admit(h, FrameAt(2, 0.0005), o);  // moved less than 0.001
  EXPECT_EQ(same, h);
  h = FrameHistory::Admit(h, FrameAt(3, 0.0005, 1.0), o);  // turned a degree
  EXPECT_EQ(h->size(), 2u);
  h = FrameHistory::Admit(h, FrameAt(4, 1.0), o);
  h = FrameHistory::Admit(h, FrameAt(5, 2.0), o);
  EXPECT_EQ(h->size(), 3u);
  EXPECT_EQ(h->FramesBack(0)->number, 5u);
  EXPECT_EQ(h->FramesBack(2)->number, 3u);
  EXPECT_EQ(h->FramesBack(99)->number, 3u);  // clamped to the oldest
}

TEST(FrameHistory, OldHistoriesStayIntactAndLostFramesAreNotBuffered) {
  FrameHistoryOptions o;
  std::shared_ptr<const FrameHistory> h = FrameHistory::Admit(nullptr, FrameAt(1, 0.0), o);
  const auto before = h;
  h = FrameHistory::Admit(h, FrameAt(2, 1.0), o);
  EXPECT_EQ(before->size(), 1u);  // a reader's snapshot does not change under it
  EXPECT_EQ(FrameHistory::Admit(h, FrameAt(3, 2.0, 0, /*valid=*/false), o), h);
  EXPECT_EQ(h->FramesBack(0)->number, 2u);  // tracking lost: the last good frame stays
}

TEST(FrameHistory, ReferenceBySecondsOrDistanceBack) {
  FrameHistoryOptions o;
  std::shared_ptr<const FrameHistory> h;
  for (uint64_t k = 1; k <= 20; ++k) h = FrameHistory::Admit(h, FrameAt(k, 0.25 * k), o);
  EXPECT_EQ(h->SecondsBack(0.5)->number, 15u);   // t = 1.5 s, 0.5 s before the newest (2.0 s)
  EXPECT_EQ(h->DistanceBack(1.0)->number, 16u);  // 4 steps of 0.25 m
  EXPECT_EQ(h->DistanceBack(100)->number, 1u);
  EXPECT_GE(h->bytes(), 20u * 1000);
}

TEST(FrameHistory, RejectsBadOptions) {
  FrameHistoryOptions o;
  o.capacity = 0;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace egoexo::server
