#include "egoexo/pipeline/pose_source.h"

#include "egoexo/common/check.h"
#include "egoexo/ground/slam_input.h"

namespace egoexo::pipeline {
namespace {

class Slam : public PoseSource {
 public:
  Slam(const slam::Calibration& calib, const slam::SlamOptions& options, bool ground_input)
      : slam_(calib, options), ground_input_(ground_input) {}

  PoseResult Pose(const Frame& frame) override {
    const slam::FrameResult r = slam_.Track(frame.image_bgr, frame.t_s);
    PoseResult out;
    out.state = SceneTrackingOf(r.state);
    if (r.has_pose) out.T_world_cam = r.T_world_cam;
    out.map_id = r.map_id;
    out.keyframe = r.keyframe;
    out.map = slam_.Map();
    out.slam = SlamStatusOf(r, out.map.get());
    if (ground_input_ && r.keyframe)
      out.ground = ground::KeyframeInput(out.map.get(), r, frame.image_bgr);
    return out;
  }
  std::string Describe() const override { return "our monocular SLAM"; }
  slam::SlamSystem* slam() override { return &slam_; }

 private:
  slam::SlamSystem slam_;
  bool ground_input_;
};

class External : public PoseSource {
 public:
  External(slam::ExternalPoses poses, std::string path, double max_dt_s)
      : poses_(std::move(poses)), path_(std::move(path)), max_dt_s_(max_dt_s) {}

  PoseResult Pose(const Frame& frame) override {
    PoseResult out;
    out.T_world_cam = poses_.PoseAt(frame.t_s, max_dt_s_);
    out.state = out.T_world_cam ? proto::SceneTracking::kExternal : proto::SceneTracking::kNoPose;
    return out;
  }
  std::string Describe() const override { return "poses " + path_; }

 private:
  slam::ExternalPoses poses_;
  std::string path_;
  double max_dt_s_;
};

class Truth : public PoseSource {
 public:
  Truth(sim::DiveSimulator* sim, int ground_every_frames)
      : sim_(sim), ground_every_(ground_every_frames) {
    EGOEXO_CHECK(ground_every_ >= 1);
  }

  PoseResult Pose(const Frame& frame) override {
    EGOEXO_CHECK(frame.truth);  // the simulator's frames only (SimulatedFrames)
    PoseResult out;
    out.state = proto::SceneTracking::kGroundTruth;
    out.T_world_cam = frame.truth->T_world_cam;
    if (frame.index % ground_every_ == 0) {
      out.keyframe = true;
      out.ground = TrueGroundInput(*sim_, *frame.truth, frame.image_bgr, &next_point_id_);
    }
    return out;
  }
  std::string Describe() const override { return "the simulator's true poses"; }

 private:
  sim::DiveSimulator* sim_;
  int ground_every_;
  uint64_t next_point_id_ = 0;
};

}  // namespace

std::unique_ptr<PoseSource> SlamPoses(const slam::Calibration& calib,
                                      const slam::SlamOptions& options, bool ground_input) {
  return std::make_unique<Slam>(calib, options, ground_input);
}
std::unique_ptr<PoseSource> ExternalPoseSource(slam::ExternalPoses poses, std::string path,
                                               double max_dt_s) {
  return std::make_unique<External>(std::move(poses), std::move(path), max_dt_s);
}
std::unique_ptr<PoseSource> TruePoses(sim::DiveSimulator* sim, int ground_every_frames) {
  return std::make_unique<Truth>(sim, ground_every_frames);
}

}  // namespace egoexo::pipeline
