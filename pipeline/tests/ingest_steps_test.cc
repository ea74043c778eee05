// The ingest steps shared by every scene source, against what they must produce.
#include "egoexo/pipeline/ingest_steps.h"

#include <gtest/gtest.h>

#include "egoexo/sim/output.h"

namespace egoexo::pipeline {
namespace {

TEST(IngestSteps, EncodeCameraFrameKeepsTheInfoAndADecodableJpeg) {
  ImageRgb8 image(64, 48);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) image.Pixel(x, y)[0] = static_cast<uint8_t>(4 * x);
  CameraFrameInfo info;
  info.number = 7;
  info.t_s = 1.25;
  info.pose_valid = false;
  info.T_world_cam.translation() = Eigen::Vector3d(1, 2, 3);
  info.quality = 90;
  info.render_ms = 3.5f;
  JpegCodec codec;
  const auto frame = EncodeCameraFrame(codec, image, info);
  EXPECT_EQ(frame->number, 7u);
  EXPECT_DOUBLE_EQ(frame->t_s, 1.25);
  EXPECT_FALSE(frame->pose_valid);
  EXPECT_TRUE(frame->T_world_cam.isApprox(info.T_world_cam));
  ASSERT_TRUE(frame->jpeg);
  EXPECT_EQ(frame->jpeg->width, 64);
  EXPECT_EQ(frame->jpeg->height, 48);
  EXPECT_EQ(frame->jpeg->quality, 90);
  EXPECT_FLOAT_EQ(frame->jpeg->render_ms, 3.5f);
  EXPECT_GE(frame->jpeg->encode_ms, 0.0f);
  EXPECT_GT(frame->jpeg->capture_time_ns, 0u);
  EXPECT_EQ(frame->jpeg->mode, proto::ViewMode::kEgo);
  const auto decoded = codec.Decode(frame->jpeg->jpeg.data(), frame->jpeg->jpeg.size());
  ASSERT_TRUE(decoded);
  EXPECT_EQ(decoded.value().width, 64);
  EXPECT_NEAR(decoded.value().Pixel(40, 10)[0], 160, 8);  // the ramp survived

  // A recorded JPEG is kept byte for byte.
  const std::vector<uint8_t> bytes = frame->jpeg->jpeg;
  const auto replayed = CameraFrameFromJpeg(bytes, 64, 48, info);
  EXPECT_EQ(replayed->jpeg->jpeg, bytes);
  EXPECT_EQ(replayed->jpeg->encode_ms, 0.0f);
}

TEST(IngestSteps, SlamStatusCountsTheMapOnlyWhenItIsTheFramesMap) {
  slam::FrameResult result;
  result.state = slam::TrackingState::kTracking;
  result.map_id = 2;
  result.tracked_points = 150;
  result.track_ms = 8.5;
  slam::MapSnapshot map;
  map.map_id = 2;
  map.keyframes.resize(5);
  map.points.resize(300);
  auto status = SlamStatusOf(result, &map);
  EXPECT_STREQ(status->state, slam::ToString(slam::TrackingState::kTracking));
  EXPECT_EQ(status->map_id, 2u);
  EXPECT_EQ(status->keyframes, 5);
  EXPECT_EQ(status->map_points, 300);
  EXPECT_EQ(status->tracked_points, 150);
  EXPECT_DOUBLE_EQ(status->track_ms, 8.5);
  map.map_id = 1;  // an older map's snapshot: its size is not this frame's map
  status = SlamStatusOf(result, &map);
  EXPECT_EQ(status->keyframes, 0);
  EXPECT_EQ(status->map_points, 0);
  EXPECT_EQ(SlamStatusOf(result, nullptr)->map_points, 0);
}

TEST(IngestSteps, SlamStatesKeepTheirNamesInTheScene) {
  for (auto state : {slam::TrackingState::kInitializing, slam::TrackingState::kTracking,
                     slam::TrackingState::kLost, slam::TrackingState::kRelocalized}) {
    EXPECT_STREQ(proto::ToString(SceneTrackingOf(state)), slam::ToString(state));
  }
}

TEST(IngestSteps, AltitudeIsAboveTheLatestPlaneOfTheSameMap) {
  ground::GroundSnapshot ground;
  const Eigen::Vector3d c(3, 4, 2.5);
  EXPECT_FALSE(AltitudeAboveGround(nullptr, c));
  EXPECT_FALSE(AltitudeAboveGround(&ground, c)) << "no plane found yet";
  ground.last.success = true;
  ground.last.plane.n = Eigen::Vector3d::UnitZ();
  ground.last.plane.d = 0.5;  // z = -0.5
  ground.last.map_id = 3;
  ASSERT_TRUE(AltitudeAboveGround(&ground, c));
  EXPECT_DOUBLE_EQ(*AltitudeAboveGround(&ground, c), 3.0);
  EXPECT_DOUBLE_EQ(*AltitudeAboveGround(&ground, c, 3u), 3.0);
  EXPECT_FALSE(AltitudeAboveGround(&ground, c, 4u)) << "another map is another world frame";
}

TEST(IngestSteps, TrueGroundInputIsTheTruePoseAndTruePointsOnTheFloor) {
  sim::DiveOptions options;
  options.camera.width = 320;
  options.camera.height = 240;
  sim::DiveSimulator sim(options);
  const sim::DiveFrame frame = sim.Render(30);
  uint64_t next_id = 100;
  const ground::GroundInput input = TrueGroundInput(sim, frame, sim::ToBgr(frame.image), &next_id);
  EXPECT_EQ(input.frame_index, 30u);
  EXPECT_DOUBLE_EQ(input.t_s, frame.t_s);
  EXPECT_TRUE(input.T_world_cam.isApprox(frame.T_world_cam));
  EXPECT_EQ(input.image_bgr.cols, 320);
  ASSERT_GT(input.points.size(), 50u);
  EXPECT_EQ(next_id, 100 + input.points.size());
  for (size_t i = 0; i < input.points.size(); ++i) {
    const ground::GroundPoint& p = input.points[i];
    EXPECT_EQ(p.id, 100 + i);
    EXPECT_GE(p.observations, 3);
    // In front of the camera, and not far above the seabed (rocks and the pipe stand on it).
    const Eigen::Vector3d p_cam = frame.T_world_cam.inverse() * p.p_world;
    EXPECT_GT(p_cam.z(), 0);
    EXPECT_LT(p.p_world.z() - sim.world().seabed().HeightAt(p.p_world.x(), p.p_world.y()), 1.5);
  }
}

}  // namespace
}  // namespace egoexo::pipeline
