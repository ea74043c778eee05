// The gap bridge (gap_bridge.h) against ground truth: views of a textured floor rendered by the
// floor's homography at known poses; the bridge places a frame after a long step from two frames
// before it, by PnP and by the essential matrix, and does not place a view of another floor.
#include "../src/gap_bridge.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "egoexo/common/error.h"
#include "egoexo/slam/slam_system.h"

namespace egoexo::slam::internal {
namespace {

constexpr double kFloorPxPerM = 1000;  // texture resolution: 1 mm per pixel
constexpr int kFloorPx = 3000;         // a 3 x 3 m floor, centred on the world origin

// Blobs of several sizes on a mid grey (what AKAZE finds), seeded.
cv::Mat FloorTexture(uint64_t seed) {
  cv::Mat noise(kFloorPx / 4, kFloorPx / 4, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 1);
  cv::Mat fine, coarse, floor;
  cv::GaussianBlur(noise, fine, cv::Size(0, 0), 1.5);
  cv::GaussianBlur(noise, coarse, cv::Size(0, 0), 5);
  cv::Mat sum = fine + 2 * coarse;
  cv::normalize(sum, sum, 30, 220, cv::NORM_MINMAX);
  sum.convertTo(floor, CV_8U);
  cv::resize(floor, floor, cv::Size(kFloorPx, kFloorPx), 0, 0, cv::INTER_CUBIC);
  return floor;
}

Calibration TestCalibration() {
  Calibration c;
  c.K = PinholeIntrinsics::FromHorizontalFov(70, 640, 480);
  return c;
}

// The floor (world z = 0) seen from T_cam_world: image = K [r1 r2 t] (floor metres from texture
// pixels).
cv::Mat Render(const cv::Mat& floor, const PinholeIntrinsics& K, const Isometry3& T_cam_world) {
  Eigen::Matrix3d K_m;
  K_m << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1;
  Eigen::Matrix3d Rt;
  Rt.col(0) = T_cam_world.linear().col(0);
  Rt.col(1) = T_cam_world.linear().col(1);
  Rt.col(2) = T_cam_world.translation();
  Eigen::Matrix3d metres_from_px;
  const double c = kFloorPx / 2.0;
  metres_from_px << 1 / kFloorPxPerM, 0, -c / kFloorPxPerM, 0, 1 / kFloorPxPerM, -c / kFloorPxPerM,
      0, 0, 1;
  const Eigen::Matrix3d H = K_m * Rt * metres_from_px;
  cv::Matx33d H_cv;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) H_cv(r, k) = H(r, k);
  cv::Mat image;
  cv::warpPerspective(floor, image, H_cv, cv::Size(K.width, K.height), cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(0));
  return image;
}

// A camera 0.8 m above the floor looking down and ahead (pitched 60 deg from the horizon), at
// (x, y) on the floor, heading `yaw_deg` about the floor's normal.
Isometry3 Camera(double x_m, double y_m, double yaw_deg) {
  const double pitch = 60 * M_PI / 180, yaw = yaw_deg * M_PI / 180;
  // Camera axes in the world: x right, y down (in the image), z along the view.
  const Eigen::Vector3d ahead(std::cos(yaw), std::sin(yaw), 0);
  const Eigen::Vector3d z = std::cos(pitch) * ahead - std::sin(pitch) * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Isometry3 T_world_cam = Isometry3::Identity();
  T_world_cam.linear().col(0) = x;
  T_world_cam.linear().col(1) = y;
  T_world_cam.linear().col(2) = z;
  T_world_cam.translation() = Eigen::Vector3d(x_m, y_m, 0.8);
  return T_world_cam.inverse();
}

struct Views {
  cv::Mat floor = FloorTexture(3);
  Calibration calib = TestCalibration();
  Isometry3 T_before = Camera(-0.30, 0, 0), T_last = Camera(-0.25, 0.01, 1);
  Isometry3 T_cur = Camera(0.05, 0.06, 8);  // 0.3 m and 7 deg on: six times the last step
  BridgeFrame before{1, Render(floor, calib.K, T_before), T_before};
  BridgeFrame last{2, Render(floor, calib.K, T_last), T_last};
  cv::Mat cur = Render(floor, calib.K, T_cur);

  // `image` (by default the view from T_cur) placed from `before` and `last` by a new bridge.
  std::optional<GapBridge::Placed> Place(const char** why, const GapBridgeOptions& o = {},
                                         const cv::Mat& image = cv::Mat()) const {
    GapBridge bridge(calib, cv::Mat(), o);
    return bridge.Locate(before, last, 3, image.empty() ? cur : image, why);
  }
};

void ExpectNear(const Isometry3& T_est, const Isometry3& T_true, double max_m, double max_deg) {
  const Eigen::Vector3d c_est = T_est.inverse().translation();
  const Eigen::Vector3d c_true = T_true.inverse().translation();
  EXPECT_LT((c_est - c_true).norm(), max_m) << c_est.transpose() << " vs " << c_true.transpose();
  const double deg =
      Eigen::AngleAxisd(T_est.linear() * T_true.linear().transpose()).angle() * 180 / M_PI;
  EXPECT_LT(deg, max_deg);
}

// The frame after a 0.3 m step placed `how`, within 2 cm and 1 deg of the truth: a prediction,
// which tracking refines against the map (its points triangulated over 5 cm at 1.6 m).
void ExpectPlaced(const GapBridgeOptions& o, const char* how, bool by_pnp) {
  Views v;
  const char* why = "";
  const auto T = v.Place(&why, o);
  ASSERT_TRUE(T) << why;
  EXPECT_STREQ(why, how);
  EXPECT_EQ(T->by_pnp, by_pnp);
  ExpectNear(T->T_cam_world, v.T_cur, 0.02, 1.0);
}

TEST(GapBridge, PlacesAFrameAfterALongStepByPnp) { ExpectPlaced({}, "placed by PnP", true); }

TEST(GapBridge, PlacesItByTwoViewGeometryWhenPnpIsNotTried) {
  GapBridgeOptions o;
  o.min_points = 1000000;  // never PnP: two-view geometry, the points' depths for the scale
  // Only a floor in view: the homography's decomposition, not the essential matrix (a plane
  // leaves it undetermined).
  ExpectPlaced(o, "placed by the homography", false);
}

TEST(GapBridge, DoesNotPlaceAViewOfAnotherFloor) {
  Views v;
  const char* why = "";
  EXPECT_FALSE(v.Place(&why, {}, Render(FloorTexture(99), v.calib.K, v.T_cur)))
      << "placed a view of an unrelated floor";
  EXPECT_STRNE(why, "");
}

TEST(GapBridge, DoesNotPlaceABlankOrTinyFrameAndDoesNotThrow) {
  Views v;
  const char* why = "";
  EXPECT_FALSE(v.Place(&why, {}, cv::Mat(v.calib.K.height, v.calib.K.width, CV_8U, cv::Scalar(0))));
  EXPECT_STRNE(why, "");
  EXPECT_FALSE(v.Place(&why, {}, cv::Mat(4, 4, CV_8U, cv::Scalar(128))));
  EXPECT_STRNE(why, "");
}

// Defaults pass Check(); `spoil` makes one value bad, and Check() then rejects it.
template <typename Options, typename Spoil>
void ExpectCheckRejects(Spoil spoil) {
  Options o;
  EXPECT_NO_THROW(o.Check());
  spoil(o);
  EXPECT_THROW(o.Check(), InputError);
}

TEST(GapBridge, OptionsAreChecked) {
  ExpectCheckRejects<GapBridgeOptions>([](GapBridgeOptions& o) { o.ratio = 1.5; });
  ExpectCheckRejects<GapBridgeOptions>([](GapBridgeOptions& o) { o.max_width_px = 10; });
  // Its use in tracking: the backoff after repeated failures.
  ExpectCheckRejects<SlamOptions>([](SlamOptions& o) { o.bridge_failures_before_backoff = 0; });
  ExpectCheckRejects<SlamOptions>([](SlamOptions& o) { o.bridge_max_retry_frames = 0; });
}

}  // namespace
}  // namespace egoexo::slam::internal
