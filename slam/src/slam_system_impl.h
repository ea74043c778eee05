// Internal to slam/: the state of SlamSystem's implementation, shared by the files that
// implement it (each a part of the tracking thread's work):
//   slam_system.cc      the public API, Track() (the per-frame state machine), maps, keyframes
//   slam_initialize.cc  the two-view start of a map, and its placement into a continued map
//   slam_tracking.cc    motion model, reference keyframe, local map, relocalisation
//   slam_bridging.cc    the AKAZE gap bridge in tracking: lost frames, checked steps, restarts
//   slam_given_poses.cc TrackWithPose(): mapping with every pose given (an external SLAM's)
// Everything here belongs to the tracking thread (the one that calls SlamSystem::Track), except
// `stats` (stats_mutex) and what LocalMapper shares through its own locks.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "egoexo/slam/slam_system.h"
#include "gap_bridge.h"
#include "local_mapper.h"
#include "map_types.h"
#include "matcher.h"
#include "orb_extractor.h"

namespace egoexo::slam {

using namespace internal;  // NOLINT: the files that include this are the namespace's only clients

// A frame's pose as recorded for the final trajectory: relative to its reference keyframe, so
// that it follows the keyframe when bundle adjustment moves it.
struct FrameRecord {
  double t_s = 0;
  uint32_t map_id = 0;
  KeyFrame* reference = nullptr;  // nullptr: no pose for this frame
  Isometry3 T_cam_ref = Isometry3::Identity();
};

struct SlamSystem::Impl {
  Calibration calibration;
  SlamOptions options;
  PinholeIntrinsics K;
  std::unique_ptr<OrbExtractor> extractor;
  std::unique_ptr<GapBridge> gap_bridge;  // null when off
  ScalePyramid pyramid;
  cv::Mat mask;
  int keyframe_interval = 30;  // frames (the frame rate)
  double frame_period_s = 1.0 / 30;
  bool clock_started = false;  // the video clock (t_s) against the wall clock (live waits)
  std::chrono::steady_clock::time_point clock_wall;
  double clock_t_s = 0, clock_last_t_s = 0;

  std::vector<std::shared_ptr<internal::Map>> maps;  // every map started; the last is current
  std::shared_ptr<internal::Map> map;
  std::unique_ptr<LocalMapper> mapper;

  // Tracking state: the tracking thread only.
  TrackingState state = TrackingState::kInitializing;
  uint64_t frame_count = 0;
  std::optional<Frame> init_reference;
  std::vector<Eigen::Vector2d> init_prev_uv;  // where each reference keypoint was last matched
  Frame last;
  bool have_last = false;
  KeyFrame* last_reference = nullptr;  // the last frame's pose follows this keyframe's
  Isometry3 T_last_ref = Isometry3::Identity();
  KeyFrame* prev_reference = nullptr;  // and the frame before it (for the velocity)
  Isometry3 T_prev_ref = Isometry3::Identity();
  // The gap bridge (gap_bridge.h): the last two frames with a pose in this map's world, tracked
  // (the pose follows their reference keyframe, which bundle adjustment moves) or, while lost,
  // placed by the bridge (`reference` null, the pose as placed: a chain across the gap) ...
  struct PlacedFrame {
    uint64_t id = 0;
    cv::Mat gray;
    KeyFrame* reference = nullptr;
    Isometry3 T_cam_ref = Isometry3::Identity();  // T_cam_world when `reference` is null
  };
  std::deque<PlacedFrame> placed;
  // ... and the poses it gave since tracking was lost, by frame id: a re-initialisation between
  // two of them is placed in this map instead of starting a new one (ContinueMap).
  std::map<uint64_t, Isometry3> bridged_T_cam_world;
  // Placements that failed in a row from the same last placed frame, and the frame of the last
  // attempt: the backoff (bridge_failures_before_backoff).
  int bridge_failures = 0;
  uint64_t bridge_failures_from = 0, bridge_last_try = 0;
  bool continuing_map = false;  // initialising a continuation of `map` after a loss
  int piece_keyframes = 0;      // keyframes since the map or its continuation started
  bool velocity_valid = false;
  Isometry3 velocity = Isometry3::Identity();  // T_cam_world(k) * T_cam_world(k-1)^-1
  double velocity_dt_s = 0;                    // t(k) - t(k-1): the time `velocity` took
  KeyFrame* reference_kf = nullptr;
  uint64_t last_keyframe_frame = 0;
  uint64_t last_reloc_frame = 0;
  double lost_since_t_s = -1;
  uint64_t lost_since_frame = 0;
  bool announce_new_map = false;
  std::vector<KeyFrame*> local_keyframes;
  std::vector<FrameRecord> records;

  mutable std::mutex stats_mutex;
  SlamStats stats;
  std::vector<double> track_ms;
  std::shared_ptr<const MapSnapshot> empty_snapshot = std::make_shared<MapSnapshot>();

  Impl(const Calibration& c, const SlamOptions& o) : calibration(c), options(o), K(c.K) {}

  // A new map and tracking from scratch in it.
  void StartNewMap();
  // Only the new map object (counted; announced on its first pose unless it is the first map),
  // tracking state untouched: an initialisation under way moves into it.
  void SwitchToNewMap();
  // After a loss that the bridge followed: initialise again, in this map (Initialize places the
  // new start by the bridged poses of its two frames, or starts a new map when it cannot).
  void ContinueMap();
  void ResetTracking();
  bool Initialize(Frame& cur);
  // The new start's Sim(3) into this map: `T_ref_world`, the first initial frame's bridged pose
  // (the two views' world is that camera), and `world_per_unit`, the bridged baseline over the
  // two views' (T_cur_ref). False (and no change) when the directions of the two baselines
  // disagree by more than bridge_max_direction_deg.
  bool PlaceInitialization(uint64_t ref_id, uint64_t cur_id, const Isometry3& T_cur_ref,
                           Isometry3* T_ref_world, double* world_per_unit) const;
  bool TrackWithMotionModel(Frame& cur);
  // Matches the last frame's points around each prediction, optimises, and keeps in `cur` the
  // result with most inliers if it has at least `min_inliers` (else `cur` is left as it was).
  bool TrackFromPredictions(const std::vector<Isometry3>& predictions, int min_inliers, Frame& cur);
  // The same with the points to match given (`queries`), not the last frame's, in windows of
  // `radius_px` then twice that (times the pyramid's window scale).
  bool TrackFromPredictions(const std::vector<Isometry3>& predictions, int min_inliers,
                            const std::vector<ProjectionQuery>& queries, double radius_px,
                            Frame& cur);
  bool TrackReferenceKeyFrame(Frame& cur);
  bool Relocalize(Frame& cur);
  // The pose from AKAZE points of the last two placed frames (gap_bridge.h) as a prediction,
  // the local map matched around it; true with `cur` tracked (else `cur` joins the chain).
  bool BridgeGap(Frame& cur);
  // The bridge's pose for `cur` from the last two placed frames (recorded), or nullopt (also
  // while backing off after repeated failures).
  std::optional<GapBridge::Placed> PlaceByBridge(const Frame& cur);
  // The bridge's failures in a row from the current last placed frame, and whether it is not
  // to try frame `frame_id` after them (bridge_failures_before_backoff).
  int BridgeFailuresInARow() const;
  bool BridgeBackingOff(uint64_t frame_id) const;
  // After a gap in the video (gap_check_s) or a jolt (check_min_support), the tracked pose
  // checked against the bridge's: on periodic texture a step of one tile period less (or more)
  // than the true one finds as many look-alike matches, and the map's scale then shrinks (SUBVO:
  // 1 cm instead of 8 across a 7 s gap, and the scale halved). Where they disagree, the local map
  // is matched around the bridge's (PnP) pose instead, and that is taken if it holds.
  void CheckStepWithBridge(Frame& cur);
  std::vector<ProjectionQuery> LocalMapQueries() const;
  void AddPlaced(PlacedFrame f);
  Isometry3 PlacedPose(const PlacedFrame& f) const {
    return f.reference ? f.T_cam_ref * f.reference->CurrentPose() : f.T_cam_ref;
  }
  // `optimise_pose` false (TrackWithPose): the pose stays as given, and a match is an outlier
  // by its reprojection error at that pose (chi² 2 DoF at 95 %).
  int TrackLocalMap(Frame& cur, bool just_relocalized, bool optimise_pose = true);
  int OptimizeFramePose(Frame& cur);
  int ClassifyAtPose(Frame& cur);  // OptimizeFramePose's outliers without moving the pose
  bool NeedKeyFrame(const Frame& cur, int tracked) const;
  KeyFrame* MakeKeyFrame(const Frame& frame);
  // The next frame: grey and colour images, features, and its record for the final trajectory.
  Frame NewFrame(const cv::Mat& image, double t_s);
  // The frame's result into the statistics (stats_mutex).
  void Count(const Frame& cur, const FrameResult& result);
  // TrackWithPose's keyframe choice (slam_given_poses.cc). Map lock held.
  bool NeedKeyFrameAtPose(const Frame& cur, int tracked) const;
};

// A normalised 64x48 thumbnail of the image (relocalisation's keyframe candidates).
cv::Mat Thumbnail(const cv::Mat& gray);
// Keypoints of the frame matched to a map point.
int MatchedPoints(const Frame& f);
// Drops the outliers of the last pose optimisation from the frame's matches.
void DropOutliers(Frame& cur);
// Projection queries for the good map points `points` holds per keypoint of `features` (a
// frame's or a keyframe's), each with the level and angle it was seen at; `outlier` (if given)
// leaves out the keypoints it marks.
std::vector<ProjectionQuery> SeenPointQueries(const std::vector<MapPointPtr>& points,
                                              const Features& features,
                                              const std::vector<bool>* outlier = nullptr);

}  // namespace egoexo::slam
