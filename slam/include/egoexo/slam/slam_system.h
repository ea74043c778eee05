// Keyframe-based monocular SLAM (ORB-SLAM's design, Mur-Artal et al. T-RO 2015/2017): ORB
// features on a grid, two-view initialisation (homography or fundamental matrix), tracking
// against the local map (predicted from the last pose, or by constant velocity when that fails),
// local mapping with Ceres bundle adjustment in its own thread, relocalisation, and a new map
// (announced) when relocalisation fails for long. Method and measurements: docs/SLAM.md.
//
// Frames: camera frames are OpenCV (x right, y down, z forward). The SLAM world is the first
// keyframe's camera frame; the scale is set so that the initial map's median depth is 1 unit.
// T_world_cam maps camera to world (p_world = T_world_cam p_cam).
//
// Threading: Track() must be called from one thread (the tracking thread) at a time; the
// mapping thread is internal. Map() and Stats() may be called from any thread; Flush() and
// FinalTrajectory() wait for the mapping thread to finish its queue.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "egoexo/common/transform.h"
#include "egoexo/slam/calibration.h"
#include "egoexo/slam/trajectory.h"

namespace egoexo::slam {

struct SlamOptions {
  // Features (ORB-SLAM: 1000 at 640x480, 2000 at KITTI size; here scaled with the image area: 1519
  // at KITTI's 1241x376).
  int features = 1000;  // per 640x480 image; scaled by area, clamped to [500, 3000]
  int pyramid_levels = 8;
  double scale_factor = 1.2;
  int fast_threshold = 20;  // FAST threshold; cells that find nothing retry with the min
  int fast_min_threshold = 7;
  // Local contrast equalisation (CLAHE) before feature extraction of an image that starves
  // FAST; clip limit 0 = never. FAST's thresholds are absolute grey levels, and dim, murky water
  // (a dive at 2.5 m altitude: grey levels 13-37) gives too few corners to start a map: the
  // synthetic dive initialised after 274 frames without it, after 11 with it, ATE 2.3 % ->
  // 0.15 % (docs/SLAM.md, "Dim images contrast-equalised").
  double contrast_clip_limit = 2.0;  // OpenCV's clip limit (about 2-4 is usual)
  int contrast_tiles = 8;            // tiles across and down the image
  // Equalise an image when at most this fraction of its 60 px cells holds a FAST corner at
  // fast_threshold (1 = every image). Measured: synthetic dives 0-7 %, real KITTI 54-84 %,
  // EuRoC 32-34 %, SUBVO 95-100 %.
  double contrast_max_strong_cells = 0.2;
  // Keypoint noise at level 0 (px), which scales every threshold and search window (ORB-SLAM's
  // are for 1 px at 640x480). 0 = 1 px per 640 px of image width.
  double keypoint_noise_px = 0;
  // Initialisation.
  int init_min_matches = 100;  // fewer matches to the reference frame: restart from this frame
  double init_min_parallax_deg = 1.0;
  int init_min_points = 100;  // map points the initial map must keep after its bundle adjustment

  // Tracking.
  int min_tracked_inliers = 30;  // fewer after the local map: the frame is lost
  int min_reloc_inliers = 50;    // a relocalisation is accepted with at least this many
  // Keyframes (ORB-SLAM): a new one when tracking sees < 90 % of the reference keyframe's points.
  double keyframe_tracked_ratio = 0.9;
  int keyframe_max_interval = 0;  // frames; 0 = the frame rate (one per second at least)
  // Local mapping.
  int triangulation_neighbours = 10;  // covisible keyframes to triangulate with (ORB-SLAM: 20)
  int local_ba_keyframes = 10;        // optimised keyframes in local bundle adjustment
  int local_ba_iterations = 10;
  double keyframe_redundancy = 0.9;  // cull a keyframe whose points are this seen by >= 3 others
  // Relocalisation, then a new map.
  double lost_new_map_s = 3.0;   // lost this long (seconds of video) after a map: start a new map
  int lost_new_map_frames = 10;  // ... and for at least this many frames (sparse video)
  int reloc_candidates = 8;      // keyframes tried per lost frame (chosen by thumbnail similarity)
  // The gap bridge (docs/SLAM.md, "Across gaps"): when tracking by projection fails, and while
  // lost, the frame is placed by AKAZE points triangulated between the last two frames with a
  // pose (ORB's corners alias on periodic texture such as tiles after a gap in sparse video);
  // placed frames chain across the gap, and when the map must start again, the new start is put
  // into the same map where the bridge placed its two frames. An AKAZE extraction (~40 ms at
  // 640x360: wider images are downscaled for it) per such frame; frames that track normally never
  // pay it.
  bool bridge_gaps = true;
  // A new start is placed by the bridge only when its baseline's direction agrees with the two
  // views' to within this angle (else a new map is started).
  double bridge_max_direction_deg = 20.0;
  // After this many frames in a row that the bridge failed to place from the same two frames,
  // it tries ever more rarely (again after 2, 4, 8 ... frames, then every bridge_max_retry_frames):
  // a camera lost for good (the dive path's blown-out floor: 91 failures) would otherwise pay the
  // AKAZE extraction on every frame (lost frames 105 ms instead of 10 ms), and live, with frames
  // dropped for it, relocalisation would get a third of the chances. SUBVO's longest run of
  // failures before a placement is 2.
  int bridge_failures_before_backoff = 3;
  int bridge_max_retry_frames = 16;
  // A frame after a gap in the video (at least this long, seconds, and 1.5 times the interval
  // before) has its tracked pose checked against the bridge's: periodic texture aliases a step
  // of about one period, likelier the longer the step (SUBVO's tiles). Checking every frame was
  // measured too: on 1 s steps the bridge's pose is the noisier one (docs/SLAM.md) ...
  double gap_check_s = 0.5;
  // ... which it fails when the steps from the last frame differ by more than this fraction of
  // the bridge's step (or the rotations by more than 2 deg).
  double gap_check_max_step_error = 0.3;
  // The same check for a frame whose chosen motion prediction found fewer than this fraction of
  // the last frame's matched points (a jolt the motion model did not foresee); 0 = never.
  double check_min_support = 0.25;
  // Offline processing: wait for the mapping thread after each keyframe so that results do not
  // depend on machine speed (the tools and tests); live use leaves it off.
  bool sync_mapping = false;
  // Live: a new keyframe waits for mapping while tracking is less than this many frame periods
  // behind the video clock (the frames' t_s against the wall clock); 0 = never (ORB-SLAM). Costs
  // at most that much latency, never throughput beyond it.
  double mapping_wait_frames = 3;
  std::string mask_path;  // optional 8-bit image, zero where no features are taken

  void Check() const;  // throws InputError naming the bad value
};

enum class TrackingState { kInitializing, kTracking, kLost, kRelocalized };
const char* ToString(TrackingState state);

// One processed frame.
struct FrameResult {
  uint64_t frame_index = 0;
  double t_s = 0;
  TrackingState state = TrackingState::kInitializing;
  bool has_pose = false;  // false while initialising and when lost
  Isometry3 T_world_cam = Isometry3::Identity();
  uint32_t map_id = 0;              // increments when a new map is started
  bool new_map = false;             // this frame started map `map_id` (say so)
  bool keyframe = false;            // this frame became a keyframe
  int tracked_points = 0;           // inlier map points
  std::vector<uint64_t> point_ids;  // ids of the map points seen (ground candidates)
  double track_ms = 0;              // wall time of Track(), this frame
};

struct MapPointInfo {
  uint64_t id = 0;
  Eigen::Vector3d p_world;
  Eigen::Vector3f colour_rgb;  // 0..1
  int observations = 0;
};

struct KeyFrameInfo {
  uint64_t id = 0;
  uint64_t frame_index = 0;
  double t_s = 0;
  Isometry3 T_world_cam = Isometry3::Identity();
  std::vector<uint64_t> point_ids;
};

// The map after the latest keyframe / bundle adjustment (immutable).
struct MapSnapshot {
  uint32_t map_id = 0;
  std::vector<KeyFrameInfo> keyframes;
  std::vector<MapPointInfo> points;
};

struct SlamStats {
  uint64_t frames = 0;
  uint64_t initializing = 0, tracking = 0, lost = 0, relocalized = 0;
  uint64_t keyframes_made = 0, keyframes_culled = 0, maps_started = 0;
  uint64_t local_ba_runs = 0;
  uint64_t frames_equalised = 0;     // features taken from the contrast-equalised image
  uint64_t frames_bridged = 0;       // frames placed by the gap bridge (bridge_gaps) ...
  uint64_t bridge_attempts = 0;      // ... of this many it tried (an AKAZE extraction each)
  uint64_t maps_continued = 0;       // re-initialisations placed into the map they followed
  uint64_t gap_steps_corrected = 0;  // frames after a gap or jolt tracked at the bridge's pose
  double median_track_ms = 0;
};

class SlamSystem {
 public:
  // Throws InputError on bad options or a mask that does not fit the calibration.
  SlamSystem(const Calibration& calibration, const SlamOptions& options);
  ~SlamSystem();
  SlamSystem(const SlamSystem&) = delete;
  SlamSystem& operator=(const SlamSystem&) = delete;

  // Tracks one frame (BGR or grey, the calibration's size; the caller checks). `t_s` seconds.
  FrameResult Track(const cv::Mat& image, double t_s);
  // Mapping with the poses held fixed (issue 25): the frame's pose is given (another SLAM's
  // T_world_cam, in its world and units) and only the map is estimated. Keyframes are chosen as
  // tracking chooses them (and every third of keyframe_max_interval while there is nothing to
  // track); points are triangulated between keyframes and refined by bundle adjustment with
  // every keyframe's pose fixed. The result's pose is the given one; its point ids are the map
  // points the frame sees. A SlamSystem takes either Track() or TrackWithPose(), not both.
  FrameResult TrackWithPose(const cv::Mat& image, double t_s, const Isometry3& T_world_cam);

  std::shared_ptr<const MapSnapshot> Map() const;
  SlamStats Stats() const;
  // Every frame's pose (with a pose) of the map with the most frames, re-expressed through its
  // reference keyframe's latest (bundle-adjusted) pose, as ORB-SLAM writes trajectories.
  std::vector<StampedPose> FinalTrajectory() const;
  // The same for every map, indexed by map id (a map whose frames all lost their pose is empty).
  std::vector<std::vector<StampedPose>> FinalTrajectories() const;
  // Finishes pending mapping work (tools call it before writing results).
  void Flush();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace egoexo::slam
