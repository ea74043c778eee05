// Where the camera's pose comes from (docs/ARCHITECTURE.md "Data flow", second column): our
// monocular SLAM, an external SLAM's TUM trajectory, or the simulator's truth. Each gives a pose
// in its own world, a tracking state and, at keyframes, the ground's input, through one
// interface.
//
// Threading: Pose() from one thread (the ingest thread); a SLAM's mapping runs on its own.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "egoexo/common/transform.h"
#include "egoexo/ground/ground_fusion.h"
#include "egoexo/pipeline/frame_source.h"
#include "egoexo/pipeline/ingest_steps.h"
#include "egoexo/proto/scene_states.h"
#include "egoexo/slam/calibration.h"
#include "egoexo/slam/external_poses.h"
#include "egoexo/slam/slam_system.h"

namespace egoexo::pipeline {

struct PoseResult {
  proto::SceneTracking state = proto::SceneTracking::kNoPose;
  // T_world_cam in the source's world: SLAM units for a SLAM (its map's first keyframe camera),
  // metres for the truth. None while initialising, lost or without a pose at that time.
  std::optional<Isometry3> T_world_cam;
  uint32_t map_id = 0;  // our SLAM's map: a new map is a new world frame
  bool keyframe = false;
  std::shared_ptr<const SlamStatus> slam;        // our SLAM's state for the page; else null
  std::shared_ptr<const slam::MapSnapshot> map;  // our SLAM's map after this frame; else null
  // A ground keyframe (pose and points in the same world as T_world_cam); none on most frames.
  std::optional<ground::GroundInput> ground;
};

class PoseSource {
 public:
  virtual ~PoseSource() = default;
  virtual PoseResult Pose(const Frame& frame) = 0;
  virtual std::string Describe() const = 0;
  // Our SLAM itself (its final trajectory and map, for evaluation); null for the others.
  virtual slam::SlamSystem* slam() { return nullptr; }
};

// Our monocular SLAM on the frames; with `ground_input`, each keyframe's pose and points.
std::unique_ptr<PoseSource> SlamPoses(const slam::Calibration& calib,
                                      const slam::SlamOptions& options, bool ground_input);
// An external SLAM's poses: the one nearest each frame's time within `max_dt_s`.
std::unique_ptr<PoseSource> ExternalPoseSource(slam::ExternalPoses poses, std::string path,
                                               double max_dt_s);
// The same poses, and a map of our ORB points triangulated along them with the poses held fixed
// (slam::SlamSystem::TrackWithPose, issue 25): each keyframe's pose and points as ground input,
// so that the ground works on another SLAM's trajectory. Frames without a pose are not mapped.
std::unique_ptr<PoseSource> ExternalPosesMapped(slam::ExternalPoses poses, std::string path,
                                                double max_dt_s, const slam::Calibration& calib,
                                                const slam::SlamOptions& options);
// The simulator's true poses (frames from SimulatedFrames), and every `ground_every_frames`-th
// frame a ground keyframe from the true points (TrueGroundInput); `sim` renders the points.
std::unique_ptr<PoseSource> TruePoses(sim::DiveSimulator* sim, int ground_every_frames);
// The same, with a ground keyframe at most every `ground_every_s` seconds of dive time (a live
// dive skips frames); `ground` false: none.
std::unique_ptr<PoseSource> TruePosesEvery(sim::DiveSimulator* sim, double ground_every_s,
                                           bool ground = true);
// `poses`' poses, with our SLAM run on every frame beside them for its state and map only (the
// demo's --slam: a monocular map has no metric scale, so the views keep the truth).
std::unique_ptr<PoseSource> WithSlamAlongside(std::unique_ptr<PoseSource> poses,
                                              const slam::Calibration& calib,
                                              const slam::SlamOptions& options);

}  // namespace egoexo::pipeline
