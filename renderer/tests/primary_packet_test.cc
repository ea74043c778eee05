#include "../src/primary_packet.h"

#include <gtest/gtest.h>

#include <random>

#include "test_util.h"

namespace egoexo::render_internal {
namespace {

// Every point of a box that projects into the image projects into its rectangle: checked on
// random boxes, poses and points, against the pinhole model (the renderer's convention: pixel x
// sees the ray through u = x).
TEST(ScreenRectOfBox, HoldsEveryVisiblePointOfTheBox) {
  const PinholeIntrinsics K = PinholeIntrinsics::FromVerticalFov(60, 320, 240);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  int in_view = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3f half(0.1f + std::abs(unit(rng)), 0.1f + std::abs(unit(rng)),
                               0.1f + std::abs(unit(rng)));
    Isometry3 T_world_mesh = Isometry3::Identity();
    T_world_mesh.linear() =
        Eigen::AngleAxisd(3 * unit(rng), Eigen::Vector3d(unit(rng), unit(rng), 1).normalized())
            .toRotationMatrix();
    T_world_mesh.translation() = Eigen::Vector3d(3 * unit(rng), 3 * unit(rng), 2 + 2 * unit(rng));
    const Isometry3 T_world_cam = Isometry3::Identity();  // looking along +z
    const PixelRect r = ScreenRectOfBox(-half, half, T_world_mesh, T_world_cam, K);
    for (int p = 0; p < 200; ++p) {
      const Eigen::Vector3f p_mesh =
          half.cwiseProduct(Eigen::Vector3f(unit(rng), unit(rng), unit(rng)));
      const Eigen::Vector3d p_cam = T_world_mesh * p_mesh.cast<double>();
      if (p_cam.z() <= 0) continue;
      const Eigen::Vector2d uv = K.Project(p_cam);
      const int x = static_cast<int>(std::floor(uv.x())), y = static_cast<int>(std::floor(uv.y()));
      if (x < 0 || y < 0 || x >= K.width || y >= K.height) continue;
      ++in_view;
      ASSERT_TRUE(x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1)
          << "trial " << trial << ": pixel " << x << "," << y << " outside [" << r.x0 << "," << r.x1
          << ")x[" << r.y0 << "," << r.y1 << ")";
    }
  }
  EXPECT_GT(in_view, 5000);  // the check saw many points
}

TEST(ScreenRectOfBox, IsEmptyBehindOrBesideTheCameraAndWholeAcrossItsPlane) {
  const PinholeIntrinsics K = PinholeIntrinsics::FromVerticalFov(60, 320, 240);
  const Eigen::Vector3f half(0.2f, 0.2f, 0.2f);
  const Isometry3 I = Isometry3::Identity();
  const PixelRect behind = ScreenRectOfBox(-half, half, At({0, 0, -1}), I, K);
  EXPECT_GE(behind.x0, behind.x1);
  const PixelRect beside = ScreenRectOfBox(-half, half, At({10, 0, 1}), I, K);  // far right
  EXPECT_GE(beside.x0, beside.x1);
  const PixelRect across = ScreenRectOfBox(-half, half, At({0.5, 0, 0.1}), I, K);
  EXPECT_EQ(across.x0, 0);
  EXPECT_EQ(across.x1, K.width);
  EXPECT_EQ(across.y1, K.height);
  const PixelRect ahead = ScreenRectOfBox(-half, half, At({0, 0, 2}), I, K);
  EXPECT_GT(ahead.x0, 0);
  EXPECT_LT(ahead.x1, K.width);
  EXPECT_LT(ahead.x0, K.cx);
  EXPECT_GT(ahead.x1, K.cx);
}

}  // namespace
}  // namespace egoexo::render_internal
