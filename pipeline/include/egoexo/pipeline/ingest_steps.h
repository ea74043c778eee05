// The steps every scene source takes between a camera frame and a scene snapshot, written once:
// the synthetic dive (server/src/demo_dive.cc), a file or live input (server/src/input_dive.cc),
// a replay (server/src/replay_dive.cc) and the ground tool (ground/tools/egoexo_ground.cc) call
// these instead of each writing them out (docs/ARCHITECTURE.md "Data flow").
//
// Threading: free functions with no state of their own; a JpegCodec belongs to one thread.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "egoexo/common/image.h"
#include "egoexo/common/transform.h"
#include "egoexo/ground/ground_fusion.h"
#include "egoexo/pipeline/camera_frame.h"
#include "egoexo/proto/scene_states.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/sim/dive.h"
#include "egoexo/slam/slam_system.h"

namespace egoexo::pipeline {

// A camera frame as its source has it: where and when it was taken.
struct CameraFrameInfo {
  uint64_t number = 0;  // from 1
  double t_s = 0;       // dive time of the exposure
  bool pose_valid = true;
  Isometry3 T_world_cam = Isometry3::Identity();
  int quality = 0;      // of the JPEG
  float render_ms = 0;  // time to make the image (the simulator's render; 0 for real frames)
};

// The camera frame around a JPEG it already has (a recording's): `width` x `height` pixels.
std::shared_ptr<const CameraFrame> CameraFrameFromJpeg(std::vector<uint8_t> jpeg, int width,
                                                       int height, const CameraFrameInfo& info);

// The camera frame of `image`, JPEG-encoded once at `info.quality` (the encode time is kept).
std::shared_ptr<const CameraFrame> EncodeCameraFrame(JpegCodec& codec, const ImageRgb8& image,
                                                     const CameraFrameInfo& info);

// The scene's tracking state for our SLAM's.
proto::SceneTracking SceneTrackingOf(slam::TrackingState state);

// The monocular SLAM's state and map size after a frame, for the page.
struct SlamStatus {
  const char* state = "initializing";  // slam::ToString(TrackingState)
  uint32_t map_id = 0;
  int keyframes = 0;
  int map_points = 0;
  int tracked_points = 0;  // in the latest frame
  double track_ms = 0;     // the latest frame's tracking time
};
// `map`: the SLAM's current map snapshot (its size counts only if it is the frame's map).
std::shared_ptr<const SlamStatus> SlamStatusOf(const slam::FrameResult& result,
                                               const slam::MapSnapshot* map);

// The camera centre's altitude above the latest fused ground plane (the paper's Eq. 10,
// h = n·c + d, world units), if that keyframe found a plane (and, given `map_id`, belongs to
// that SLAM map: another map is another world frame).
std::optional<double> AltitudeAboveGround(const ground::GroundSnapshot* ground,
                                          const Eigen::Vector3d& c_world,
                                          std::optional<uint32_t> map_id = std::nullopt);

// A ground keyframe from the simulator's truth: its true pose and the true points where corners
// are detected in it (a perfect SLAM's map, docs/GROUND.md). `sim` renders (its thread only);
// point ids continue from `*next_point_id`. A perfect map point is seen by every keyframe that
// sees it, so each gets enough observations to count.
ground::GroundInput TrueGroundInput(sim::DiveSimulator& sim, const sim::DiveFrame& frame,
                                    const cv::Mat& image_bgr, uint64_t* next_point_id);

}  // namespace egoexo::pipeline
