// Frame and pose sources against what they must give: the synthetic dive's frames with their
// truth, true poses with ground keyframes, an external trajectory by time.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "egoexo/pipeline/frame_source.h"
#include "egoexo/pipeline/ingest.h"
#include "egoexo/pipeline/pose_source.h"

namespace egoexo::pipeline {
namespace {

sim::DiveOptions SmallDive() {
  sim::DiveOptions options;
  options.camera.width = 160;
  options.camera.height = 120;
  return options;
}

TEST(Sources, SimulatedFramesCarryTheirTruthThenEnd) {
  sim::DiveSimulator sim(SmallDive());
  auto frames = SimulatedFrames(&sim, 3);
  EXPECT_EQ(frames->size_hint(), 3u);
  EXPECT_FALSE(frames->live());
  for (int i = 0; i < 3; ++i) {
    auto f = frames->Next();
    ASSERT_TRUE(f) << f.error().message;
    EXPECT_EQ(f.value().index, i);
    ASSERT_TRUE(f.value().truth);
    EXPECT_DOUBLE_EQ(f.value().t_s, f.value().truth->t_s);
    EXPECT_TRUE(f.value().truth->T_world_cam.isApprox(sim.Pose(i).T_world_cam));
    EXPECT_EQ(f.value().image_bgr.cols, 160);
    EXPECT_EQ(f.value().image_bgr.type(), CV_8UC3);
  }
  auto end = frames->Next();
  ASSERT_FALSE(end);
  EXPECT_EQ(end.error().code, "end");
}

TEST(Sources, TruePosesAreTheTruthWithAGroundKeyframeEveryNFrames) {
  sim::DiveSimulator sim(SmallDive());
  auto frames = SimulatedFrames(&sim, 6);
  auto poses = TruePoses(&sim, 3);
  EXPECT_EQ(poses->slam(), nullptr);
  uint64_t last_id = 0;
  for (int i = 0; i < 6; ++i) {
    const Frame f = frames->Next().value();
    const PoseResult p = poses->Pose(f);
    EXPECT_EQ(p.state, proto::SceneTracking::kGroundTruth);
    ASSERT_TRUE(p.T_world_cam);
    EXPECT_TRUE(p.T_world_cam->isApprox(f.truth->T_world_cam));
    EXPECT_EQ(p.ground.has_value(), i % 3 == 0) << "frame " << i;
    if (p.ground) {
      EXPECT_EQ(p.ground->frame_index, static_cast<uint64_t>(i));
      ASSERT_FALSE(p.ground->points.empty());
      EXPECT_GE(p.ground->points.front().id, last_id) << "ids go on across keyframes";
      last_id = p.ground->points.back().id + 1;
    }
  }
}

TEST(Sources, ExternalPosesByTimeAndNoPoseBetween) {
  const auto path = std::filesystem::temp_directory_path() / "egoexo_sources_test_tum.txt";
  {
    std::ofstream tum(path);
    tum << "# t tx ty tz qx qy qz qw\n0.0 0 0 0 0 0 0 1\n1.0 1 2 3 0 0 0 1\n";
  }
  auto poses = ExternalPoseSource(slam::ExternalPoses::Load(path.string()), path.string(), 0.05);
  EXPECT_NE(poses->Describe().find(path.string()), std::string::npos);
  Frame f;
  f.t_s = 1.01;
  PoseResult p = poses->Pose(f);
  EXPECT_EQ(p.state, proto::SceneTracking::kExternal);
  ASSERT_TRUE(p.T_world_cam);
  EXPECT_TRUE(p.T_world_cam->translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_FALSE(p.ground);
  f.t_s = 0.5;  // no pose within 50 ms
  p = poses->Pose(f);
  EXPECT_EQ(p.state, proto::SceneTracking::kNoPose);
  EXPECT_FALSE(p.T_world_cam);
  std::filesystem::remove(path);
}

TEST(Sources, LiveSimulatedFramesFollowTheWallClock) {
  sim::DiveOptions options = SmallDive();
  options.camera.fps = 50;
  sim::DiveSimulator sim(options);
  auto frames = LiveSimulatedFrames(&sim);
  EXPECT_TRUE(frames->live());
  const auto start = std::chrono::steady_clock::now();
  int last = -1;
  for (int i = 0; i < 6; ++i) {
    const Frame f = frames->Next().value();
    const double elapsed_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_GT(f.index, last) << "frames go forward";
    // Never a frame from the future: its exposure time has come (one frame of slack).
    EXPECT_LE(f.t_s, elapsed_s + 1.0 / 50 + 1e-3);
    EXPECT_GT(f.render_ms, 0.0f);
    last = f.index;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const Frame late = frames->Next().value();
  EXPECT_GE(late.index, last + 8) << "a consumer that fell behind skips to the frame of now";
}

TEST(Sources, TruePosesEverySecondsAndSlamAlongside) {
  sim::DiveSimulator sim(SmallDive());  // 30 fps
  auto frames = SimulatedFrames(&sim, 30);
  slam::SlamOptions slam_options;
  auto poses = WithSlamAlongside(TruePosesEvery(&sim, 0.25),
                                 slam::CalibrationFromCameraModel(sim.camera(), 30), slam_options);
  ASSERT_NE(poses->slam(), nullptr);
  std::vector<double> keyframes_s;
  for (int i = 0; i < 30; ++i) {
    const Frame f = frames->Next().value();
    const PoseResult p = poses->Pose(f);
    EXPECT_EQ(p.state, proto::SceneTracking::kGroundTruth) << "the views keep the truth";
    EXPECT_TRUE(p.T_world_cam->isApprox(f.truth->T_world_cam));
    ASSERT_TRUE(p.slam) << "our SLAM's state beside it";
    if (p.ground) keyframes_s.push_back(f.t_s);
  }
  ASSERT_EQ(keyframes_s.size(), 4u);  // t = 0, 0.267, 0.533, 0.8 at 30 fps
  for (size_t i = 1; i < keyframes_s.size(); ++i)
    EXPECT_GE(keyframes_s[i] - keyframes_s[i - 1], 0.25 - 1e-9);
  auto none = TruePosesEvery(&sim, 0.25, /*ground=*/false);
  const Frame f = SimulatedFrames(&sim, 1)->Next().value();
  EXPECT_FALSE(none->Pose(f).ground);
}

TEST(Sources, RecordingFramesReplayTheRecordedJpegsAndStayInside) {
  const auto dir = std::filesystem::temp_directory_path() / "egoexo_sources_test_rec";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "frames");
  cv::Mat image(48, 64, CV_8UC3, cv::Scalar(10, 200, 30));
  ASSERT_TRUE(cv::imwrite((dir / "frames" / "00000001.jpg").string(), image));
  ASSERT_TRUE(cv::imwrite((dir / "frames" / "00000002.jpg").string(), image));
  std::ofstream(dir / "meta.json") << "{}";
  std::ofstream(dir / "frames.csv") << "number,t_s,pose_valid,tracking_state,file\n"
                                    << "1,0.5,1,tracking,frames/00000001.jpg\n"
                                    << "2,0.6,1,tracking,../../etc/passwd\n"
                                    << "3,0.7,1,tracking,/etc/passwd\n"
                                    << "4,not-a-time,1,tracking,frames/00000002.jpg\n"
                                    << "5,0.9,1,tracking,frames/00000002.jpg\n";
  bool opened_files = false;
  auto frames = RecordingOrFiles(dir.string(), [&]() -> slam::ImageSource {
    opened_files = true;
    return slam::ImageSource::OpenFolder((dir / "frames").string(), 10);
  });
  EXPECT_FALSE(opened_files) << "a recording folder is read as a recording";
  EXPECT_EQ(
      RecordingOrFiles((dir / "frames").string(),
                       [&] { return slam::ImageSource::OpenFolder((dir / "frames").string(), 10); })
          ->size_hint(),
      2u)
      << "any other folder as files";
  EXPECT_EQ(frames->size_hint(), 5u);
  auto first = frames->Next();
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_DOUBLE_EQ(first.value().t_s, 0.5);
  EXPECT_EQ(first.value().image_bgr.cols, 64);
  EXPECT_NEAR(first.value().image_bgr.at<cv::Vec3b>(10, 10)[1], 200, 8);
  for (const char* why : {"leaves the folder (..)", "is an absolute path", "malformed"}) {
    auto bad = frames->Next();
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, "unreadable_frame");
    EXPECT_NE(bad.error().message.find(why), std::string::npos) << bad.error().message;
  }
  auto last = frames->Next();
  ASSERT_TRUE(last) << last.error().message;
  EXPECT_EQ(last.value().index, 4);
  EXPECT_EQ(frames->Next().error().code, "end");
  std::filesystem::remove_all(dir);
  EXPECT_THROW(RecordingFrames(dir.string()), InputError);
}

// A pose source that fails on every other frame, as a SLAM may on a degenerate image.
class Flaky : public PoseSource {
 public:
  PoseResult Pose(const Frame& frame) override {
    if (frame.index % 2 == 1) throw std::runtime_error("degenerate");
    return PoseResult{};
  }
  std::string Describe() const override { return "flaky"; }
};

TEST(Ingest, PosesEachFrameAndNamesWhatFails) {
  sim::DiveSimulator sim(SmallDive());
  auto frames = SimulatedFrames(&sim, 3);
  Flaky poses;
  Ingest ingest(frames.get(), &poses, 160, 120, "calib.yaml");
  auto first = ingest.Next();
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_EQ(first.value().frame.index, 0);
  auto second = ingest.Next();
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, "frame_failed");
  EXPECT_NE(second.error().message.find("synthetic frame 1 skipped: degenerate"), std::string::npos)
      << second.error().message;
  EXPECT_TRUE(ingest.Next()) << "the input goes on after a failed frame";
  EXPECT_EQ(ingest.Next().error().code, "end");
}

TEST(Ingest, RefusesFramesTheCalibrationDoesNotFit) {
  sim::DiveSimulator sim(SmallDive());
  auto frames = SimulatedFrames(&sim, 1);
  auto poses = TruePoses(&sim, 5);
  Ingest ingest(frames.get(), poses.get(), 640, 480, "other.yaml");
  auto step = ingest.Next();
  ASSERT_FALSE(step);
  EXPECT_EQ(step.error().code, "wrong_size");
  EXPECT_NE(step.error().message.find("is 160x120 but calibration other.yaml says 640x480"),
            std::string::npos)
      << step.error().message;
}

}  // namespace
}  // namespace egoexo::pipeline
