#include "egoexo/pipeline/pose_source.h"

#include <cstdio>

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
    out.map_id = r.map_id;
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
    posed_ += out.T_world_cam.has_value();
    // A trajectory in another clock (ORB-SLAM3 writes the images' own timestamps; a video's
    // frames count from 0) gives no frame a pose: said once, with both time ranges, rather than
    // a dive that silently has no views.
    if (++frames_ == kFramesBeforeWarning && posed_ == 0 && !poses_.poses().empty()) {
      std::fprintf(stderr,
                   "egoexo-server: --poses %s covers t = %.3f to %.3f s, but none of the first %d "
                   "frames (t = %.3f to %.3f s) lies within %.3f s of a pose: are the "
                   "trajectory's times the images' timestamps?\n",
                   path_.c_str(), poses_.poses().front().t_s, poses_.poses().back().t_s,
                   kFramesBeforeWarning, first_t_s_, frame.t_s, max_dt_s_);
    }
    if (frames_ == 1) first_t_s_ = frame.t_s;
    return out;
  }
  std::string Describe() const override { return "poses " + path_; }

 private:
  static constexpr int kFramesBeforeWarning = 10;
  slam::ExternalPoses poses_;
  std::string path_;
  double max_dt_s_;
  int frames_ = 0, posed_ = 0;
  double first_t_s_ = 0;
};

// External poses with our points mapped along them (TrackWithPose).
class ExternalMapped : public PoseSource {
 public:
  ExternalMapped(slam::ExternalPoses poses, std::string path, double max_dt_s,
                 const slam::Calibration& calib, const slam::SlamOptions& options)
      : external_(std::move(poses), std::move(path), max_dt_s), slam_(calib, options) {}

  PoseResult Pose(const Frame& frame) override {
    PoseResult out = external_.Pose(frame);
    if (!out.T_world_cam) return out;
    const slam::FrameResult r = slam_.TrackWithPose(frame.image_bgr, frame.t_s, *out.T_world_cam);
    out.keyframe = r.keyframe;
    out.map_id = r.map_id;
    out.map = slam_.Map();
    if (r.keyframe) out.ground = ground::KeyframeInput(out.map.get(), r, frame.image_bgr);
    return out;
  }
  std::string Describe() const override {
    return external_.Describe() + ", our ORB points mapped along them";
  }
  slam::SlamSystem* slam() override { return &slam_; }

 private:
  External external_;
  slam::SlamSystem slam_;
};

class Truth : public PoseSource {
 public:
  // A ground keyframe every `every_frames` frames, or (every_frames 0) at most every `every_s`
  // seconds; neither: none.
  Truth(sim::DiveSimulator* sim, int every_frames, double every_s)
      : sim_(sim), ground_every_(every_frames), ground_every_s_(every_s) {
    EGOEXO_CHECK(ground_every_ >= 0 && ground_every_s_ >= 0);
  }

  PoseResult Pose(const Frame& frame) override {
    EGOEXO_CHECK(frame.truth);  // the simulator's frames only (SimulatedFrames)
    PoseResult out;
    out.state = proto::SceneTracking::kGroundTruth;
    out.T_world_cam = frame.truth->T_world_cam;
    const bool keyframe = ground_every_ > 0     ? frame.index % ground_every_ == 0
                          : ground_every_s_ > 0 ? frame.t_s >= next_ground_s_
                                                : false;
    if (keyframe) {
      next_ground_s_ = frame.t_s + ground_every_s_;
      out.keyframe = true;
      out.ground = TrueGroundInput(*sim_, *frame.truth, frame.image_bgr, &next_point_id_);
    }
    return out;
  }
  std::string Describe() const override { return "the simulator's true poses"; }

 private:
  sim::DiveSimulator* sim_;
  int ground_every_;
  double ground_every_s_;
  double next_ground_s_ = 0;
  uint64_t next_point_id_ = 0;
};

class SlamAlongside : public PoseSource {
 public:
  SlamAlongside(std::unique_ptr<PoseSource> poses, const slam::Calibration& calib,
                const slam::SlamOptions& options)
      : poses_(std::move(poses)), slam_(calib, options, /*ground_input=*/false) {}
  PoseResult Pose(const Frame& frame) override {
    PoseResult out = poses_->Pose(frame);
    const PoseResult ours = slam_.Pose(frame);
    out.slam = ours.slam;
    out.map = ours.map;
    return out;
  }
  std::string Describe() const override {
    return poses_->Describe() + ", our monocular SLAM beside them";
  }
  slam::SlamSystem* slam() override { return slam_.slam(); }

 private:
  std::unique_ptr<PoseSource> poses_;
  Slam slam_;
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
std::unique_ptr<PoseSource> ExternalPosesMapped(slam::ExternalPoses poses, std::string path,
                                                double max_dt_s, const slam::Calibration& calib,
                                                const slam::SlamOptions& options) {
  return std::make_unique<ExternalMapped>(std::move(poses), std::move(path), max_dt_s, calib,
                                          options);
}
std::unique_ptr<PoseSource> TruePoses(sim::DiveSimulator* sim, int ground_every_frames) {
  EGOEXO_CHECK(ground_every_frames >= 1);
  return std::make_unique<Truth>(sim, ground_every_frames, 0.0);
}
std::unique_ptr<PoseSource> TruePosesEvery(sim::DiveSimulator* sim, double ground_every_s,
                                           bool ground) {
  EGOEXO_CHECK(ground_every_s > 0);
  return std::make_unique<Truth>(sim, 0, ground ? ground_every_s : 0.0);
}
std::unique_ptr<PoseSource> WithSlamAlongside(std::unique_ptr<PoseSource> poses,
                                              const slam::Calibration& calib,
                                              const slam::SlamOptions& options) {
  return std::make_unique<SlamAlongside>(std::move(poses), calib, options);
}

}  // namespace egoexo::pipeline
