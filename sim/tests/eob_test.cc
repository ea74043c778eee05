// EOB with the synthetic dive's true poses: the model drawn into past frames lands where the
// correct equation (renderer/eob.h) projects it, for f from 0 to 100 frames back.
#include "egoexo/renderer/eob.h"

#include <gtest/gtest.h>

#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/sim/dive.h"

namespace egoexo::sim {
namespace {

DiveOptions GeometryDive() {
  DiveOptions o;
  o.world.seabed.texture_px = 512;
  o.image.lamps = o.image.water = o.image.vignetting = o.image.noise = false;
  o.camera.distortion = {-0.28, 0.08, 0.0005, -0.0004, 0.0};  // a real ROV camera's barrel
  // Looking nearly straight ahead, so that the vehicle stays in view of its past frames from a
  // few frames back on (tilted 20 degrees down, it is above the picture until f ~ 100).
  o.camera.tilt_down_deg = 3;
  return o;
}

TEST(Eob, ModelPointsLandOnTheirProjectionForEveryEobDistance) {
  DiveSimulator sim(GeometryDive());
  const CameraModel camera = sim.camera();
  const int current = 600;
  const Isometry3 T_world_body = sim.Pose(current).T_world_body;
  // Points on the vehicle (body frame, metres): the corners of its frame and its top.
  std::vector<Eigen::Vector3d> points;
  for (double x : {-0.2, 0.0, 0.2}) {
    for (double y : {-0.15, 0.0, 0.15}) {
      points.emplace_back(x, y, 0.15);   // the top
      points.emplace_back(x, y, -0.12);  // the bottom
    }
  }
  Material marker;
  marker.albedo = {1, 1, 1};
  marker.emission = 1.0f;
  const ImageRgb8 black(camera.K.width, camera.K.height);
  int checked = 0;
  for (const Eigen::Vector3d& p_body : points) {
    // A small flat-lit sphere at the point: its blob's centroid is its centre.
    auto mesh = std::make_shared<Mesh>(MakeSphere(0.006f, 32, marker));
    for (auto& v : mesh->positions) v += p_body.cast<float>();
    EobCompositor compositor(mesh, {});
    for (int f : {0, 5, 10, 20, 40, 60, 80, 100}) {
      const Isometry3 T_world_cam_r = sim.Pose(current - f).T_world_cam;
      ImageRgb8 out;
      compositor.Compose(black, camera, T_world_cam_r, T_world_body, 1.0f, &out);
      const auto drawn = ChangedPixelCentroid(out, black, 30);
      const auto expected = ProjectIntoPastFrame(camera, T_world_cam_r, T_world_body, p_body);
      if (f == 0) {
        EXPECT_FALSE(expected.has_value());  // the camera sits at the nose
      }
      if (!expected) {
        // Behind the reference camera (the rear of the vehicle, a few frames back): not drawn.
        EXPECT_FALSE(drawn.has_value()) << "f " << f;
        continue;
      }
      // Out of the picture, or so near its edge that the border cuts the marker's blob.
      const double margin = 12;
      if (expected->x() < margin || expected->y() < margin ||
          expected->x() > camera.K.width - 1 - margin ||
          expected->y() > camera.K.height - 1 - margin) {
        continue;
      }
      ASSERT_TRUE(drawn.has_value()) << "f " << f << ": marker not drawn";
      EXPECT_LT((*drawn - *expected).norm(), 0.5)
          << "f " << f << ": drawn at " << drawn->transpose() << ", projects to "
          << expected->transpose();
      ++checked;
    }
  }
  EXPECT_GE(checked, 60) << "too few points in view to check";
}

TEST(Eob, CompositeKeepsThePastFrameAroundTheVehicle) {
  DiveOptions o = GeometryDive();
  DiveSimulator sim(o);
  const CameraModel camera = sim.camera();
  const DiveFrame past = sim.Render(500);  // 100 frames (3.3 s, 1 m) back
  const Isometry3 T_world_body = sim.Pose(600).T_world_body;
  EobCompositor compositor(MakeProceduralRov().mesh, {});
  ImageRgb8 out;
  compositor.Compose(past.image, camera, past.T_world_cam, T_world_body, 1.0f, &out);
  const auto where = ChangedPixelCentroid(out, past.image, 30);
  ASSERT_TRUE(where.has_value()) << "the ROV is not in the picture 100 frames back";
  const auto centre =
      ProjectIntoPastFrame(camera, past.T_world_cam, T_world_body, Eigen::Vector3d::Zero());
  ASSERT_TRUE(centre.has_value());
  EXPECT_LT((*where - *centre).norm(), 25.0);  // the ROV's pixels centre near its centre
  // Far from the vehicle, every pixel is the past frame's own.
  int changed_far = 0;
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      if ((Eigen::Vector2d(x, y) - *centre).norm() < 200) continue;
      for (int k = 0; k < 3; ++k) changed_far += out.Pixel(x, y)[k] != past.image.Pixel(x, y)[k];
    }
  }
  EXPECT_EQ(changed_far, 0);
}

}  // namespace
}  // namespace egoexo::sim
