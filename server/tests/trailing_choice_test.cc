// The trailing view's "auto" frame against known geometry: a vehicle moving along world x with a
// level camera on its axis, buffered every 0.1 m.
#include "trailing_choice.h"

#include <gtest/gtest.h>

#include "egoexo/common/error.h"

namespace egoexo::server {
namespace {

// The camera looking along world +x from (x, 0, 0): x_cam = -y, y_cam = -z, z_cam = x.
Isometry3 CameraAt(double x) {
  Isometry3 T = Isometry3::Identity();
  T.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T.translation() = Eigen::Vector3d(x, 0, 0);
  return T;
}

std::shared_ptr<const FrameHistory> Path(int frames, double step_m) {
  std::shared_ptr<const FrameHistory> h;
  for (int k = 0; k < frames; ++k) {
    auto f = std::make_shared<CameraFrame>();
    f->number = static_cast<uint64_t>(k + 1);
    f->T_world_cam = CameraAt(k * step_m);
    f->jpeg = std::make_shared<EncodedFrame>();  // the history keeps only frames with one
    h = FrameHistory::Admit(h, f, FrameHistoryOptions{});
  }
  EXPECT_EQ(h ? h->size() : 0u, static_cast<size_t>(frames));
  return h;
}

TEST(AutoTrailing, TheNewestFrameThatShowsTheWholeVehicleAtAUsefulSize) {
  const PinholeIntrinsics K = PinholeIntrinsics::FromHorizontalFov(80, 640, 480);
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-0.23, -0.17, -0.13),
                                Eigen::Vector3d(0.23, 0.17, 0.13));  // a BlueROV2-sized box
  const auto history = Path(60, 0.1);                                // cameras at x = 0 ... 5.9 m
  Isometry3 body = Isometry3::Identity();
  body.translation() = Eigen::Vector3d(6.0, 0, 0);  // 0.1 m ahead of the newest camera
  const CameraFrame* chosen = AutoTrailingFrame(*history, body, box, K);
  ASSERT_NE(chosen, nullptr);
  // Its projection: whole, inside the margins, 15-70 % of the height; every newer frame fails.
  const AutoTrailingOptions o;
  Eigen::Vector2d lo, hi;
  ASSERT_TRUE(ProjectBox(box, body, chosen->T_world_cam, K, &lo, &hi));
  const double height = (hi.y() - lo.y()) / K.height;
  EXPECT_GE(height, o.min_height_fraction);
  EXPECT_LE(height, o.max_height_fraction);
  EXPECT_GE(lo.minCoeff(), 0.05 * 480);
  EXPECT_LE(hi.x(), 640 * 0.95);
  for (const auto& f : history->frames()) {
    if (f->number <= chosen->number) continue;
    Eigen::Vector2d l, h;
    const bool whole = ProjectBox(box, body, f->T_world_cam, K, &l, &h);
    EXPECT_TRUE(!whole || (h.y() - l.y()) / K.height > o.max_height_fraction)
        << "frame " << f->number << " is newer and would do";
  }
  // The geometry: the box's near face (x = 5.77 m) at depth d projects 0.26 m to fy * 0.26 / d
  // pixels, so 70 % of 480 needs d >= fy * 0.26 / 336: the camera at most 5.77 - d.
  const double d_min = K.fy * 0.26 / (0.7 * 480);
  EXPECT_NEAR(chosen->T_world_cam.translation().x(), 5.77 - d_min, 0.1);
}

TEST(AutoTrailing, NoneWhenEveryFrameIsTooCloseOrLooksAway) {
  const PinholeIntrinsics K = PinholeIntrinsics::FromHorizontalFov(80, 640, 480);
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-0.23, -0.17, -0.13),
                                Eigen::Vector3d(0.23, 0.17, 0.13));
  const auto history = Path(3, 0.05);  // cameras within 0.1 m of each other
  Isometry3 body = Isometry3::Identity();
  body.translation() = Eigen::Vector3d(0.3, 0, 0);  // the vehicle almost on the lens
  EXPECT_EQ(AutoTrailingFrame(*history, body, box, K), nullptr);
  body.translation() = Eigen::Vector3d(-3.0, 0, 0);  // behind every camera
  EXPECT_EQ(AutoTrailingFrame(*history, body, box, K), nullptr);
  EXPECT_EQ(AutoTrailingFrame(*history, body, Eigen::AlignedBox3d(), K), nullptr);  // no box
}

TEST(AutoTrailing, ACameraInsideOrBesideTheVehicleIsTooClose) {
  const PinholeIntrinsics K = PinholeIntrinsics::FromHorizontalFov(80, 640, 480);
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-0.23, -0.17, -0.13),
                                Eigen::Vector3d(0.23, 0.17, 0.13));
  Isometry3 body = Isometry3::Identity();
  body.translation() = Eigen::Vector3d(2.0, 0, 0);
  EXPECT_TRUE(CameraInsideVehicle(box, body, CameraAt(2.0), K));   // at its centre
  EXPECT_TRUE(CameraInsideVehicle(box, body, CameraAt(1.9), K));   // its back half around it
  EXPECT_FALSE(CameraInsideVehicle(box, body, CameraAt(1.5), K));  // 0.5 m back: behind it
  EXPECT_FALSE(CameraInsideVehicle(Eigen::AlignedBox3d(), body, CameraAt(2.0), K));  // unknown
}

TEST(AutoTrailing, OptionsAreChecked) {
  AutoTrailingOptions o;
  EXPECT_NO_THROW(o.Check());
  o.min_height_fraction = 0.8;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace egoexo::server
