#include "egoexo/slam/slam_system.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <thread>

#include "bundle_adjustment.h"
#include "egoexo/common/error.h"
#include "egoexo/common/snapshot.h"
#include "gap_bridge.h"
#include "geometry.h"
#include "local_mapper.h"
#include "map_types.h"
#include "matcher.h"
#include "orb_extractor.h"

namespace egoexo::slam {

using namespace internal;  // NOLINT: this file is the internal namespace's only client

const char* ToString(TrackingState state) {
  switch (state) {
    case TrackingState::kInitializing:
      return "initializing";
    case TrackingState::kTracking:
      return "tracking";
    case TrackingState::kLost:
      return "lost";
    case TrackingState::kRelocalized:
      return "relocalized";
  }
  return "unknown";
}

void SlamOptions::Check() const {
  auto fail = [](const std::string& what) { throw InputError("SLAM option " + what); };
  if (features < 100 || features > 10000) fail("features must be in [100, 10000]");
  if (pyramid_levels < 1 || pyramid_levels > 12) fail("pyramid_levels must be in [1, 12]");
  if (!(scale_factor > 1.0 && scale_factor < 2.0)) fail("scale_factor must be in (1, 2)");
  if (fast_min_threshold < 1 || fast_threshold < fast_min_threshold)
    fail("fast thresholds must satisfy 1 <= fast_min_threshold <= fast_threshold");
  if (!(contrast_clip_limit == 0 || (contrast_clip_limit >= 1 && contrast_clip_limit <= 40)))
    fail("contrast_clip_limit must be 0 (off) or in [1, 40]");
  if (contrast_tiles < 1 || contrast_tiles > 64) fail("contrast_tiles must be in [1, 64]");
  if (!(contrast_max_strong_cells >= 0 && contrast_max_strong_cells <= 1))
    fail("contrast_max_strong_cells must be in [0, 1]");
  if (init_min_matches < 20) fail("init_min_matches must be >= 20");
  if (!(init_min_parallax_deg > 0)) fail("init_min_parallax_deg must be > 0");
  if (init_min_points < 20) fail("init_min_points must be >= 20");
  if (!(keypoint_noise_px >= 0 && keypoint_noise_px <= 10))
    fail("keypoint_noise_px must be in [0, 10]");
  if (min_tracked_inliers < 10) fail("min_tracked_inliers must be >= 10");
  if (min_reloc_inliers < min_tracked_inliers)
    fail("min_reloc_inliers must be >= min_tracked_inliers");
  if (!(keyframe_tracked_ratio > 0 && keyframe_tracked_ratio < 1))
    fail("keyframe_tracked_ratio must be in (0, 1)");
  if (!(mapping_wait_frames >= 0 && mapping_wait_frames <= 30))
    fail("mapping_wait_frames must be in [0, 30]");
  if (keyframe_max_interval < 0) fail("keyframe_max_interval must be >= 0");
  if (triangulation_neighbours < 1) fail("triangulation_neighbours must be >= 1");
  if (local_ba_keyframes < 1) fail("local_ba_keyframes must be >= 1");
  if (local_ba_iterations < 1) fail("local_ba_iterations must be >= 1");
  if (!(keyframe_redundancy > 0 && keyframe_redundancy <= 1))
    fail("keyframe_redundancy must be in (0, 1]");
  if (!(lost_new_map_s >= 0)) fail("lost_new_map_s must be >= 0");
  if (lost_new_map_frames < 0) fail("lost_new_map_frames must be >= 0");
  if (reloc_candidates < 1) fail("reloc_candidates must be >= 1");
  if (!(bridge_max_direction_deg > 0 && bridge_max_direction_deg <= 90))
    fail("bridge_max_direction_deg must be in (0, 90]");
  if (!(gap_check_s > 0)) fail("gap_check_s must be > 0");
  if (!(gap_check_max_step_error > 0)) fail("gap_check_max_step_error must be > 0");
  if (!(check_min_support >= 0 && check_min_support <= 1))
    fail("check_min_support must be in [0, 1]");
}

namespace {

cv::Mat Thumbnail(const cv::Mat& gray) {
  cv::Mat small, blurred;
  cv::resize(gray, small, cv::Size(64, 48), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(small, blurred, cv::Size(5, 5), 1.5);
  cv::Mat f;
  blurred.convertTo(f, CV_32F);
  cv::Scalar mean, stddev;
  cv::meanStdDev(f, mean, stddev);
  f = (f - mean[0]) / std::max(1.0, stddev[0]);  // zero-mean, unit variance: robust to lighting
  return f;
}

struct FrameRecord {
  double t_s = 0;
  uint32_t map_id = 0;
  KeyFrame* reference = nullptr;  // nullptr: no pose for this frame
  Isometry3 T_cam_ref = Isometry3::Identity();
};

}  // namespace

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
  // The bridge's pose for `cur` from the last two placed frames (recorded), or nullopt.
  std::optional<GapBridge::Placed> PlaceByBridge(const Frame& cur);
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
  int TrackLocalMap(Frame& cur, bool just_relocalized);
  int OptimizeFramePose(Frame& cur);
  bool NeedKeyFrame(const Frame& cur, int tracked) const;
  KeyFrame* MakeKeyFrame(const Frame& frame);
};

void SlamSystem::Impl::StartNewMap() {
  SwitchToNewMap();
  ResetTracking();
}

void SlamSystem::Impl::SwitchToNewMap() {
  map = std::make_shared<internal::Map>();
  map->map_id = static_cast<uint32_t>(maps.size());
  maps.push_back(map);
  announce_new_map = maps.size() > 1;
  placed.clear();  // poses in the old map's world
  bridged_T_cam_world.clear();
  continuing_map = false;
  std::lock_guard<std::mutex> lock(stats_mutex);
  ++stats.maps_started;
}

void SlamSystem::Impl::ContinueMap() {
  continuing_map = true;
  ResetTracking();
}

void SlamSystem::Impl::ResetTracking() {
  piece_keyframes = 0;
  init_reference.reset();
  have_last = false;
  velocity_valid = false;
  velocity_dt_s = 0;
  reference_kf = nullptr;
  last_reference = nullptr;
  prev_reference = nullptr;
  lost_since_t_s = -1;
  local_keyframes.clear();
  state = TrackingState::kInitializing;
}

KeyFrame* SlamSystem::Impl::MakeKeyFrame(const Frame& frame) {
  auto kf = std::make_unique<KeyFrame>();
  kf->id = map->next_keyframe_id++;
  kf->frame_id = frame.id;
  kf->t_s = frame.t_s;
  kf->features = frame.features;
  kf->points.assign(frame.points.size(), nullptr);
  for (size_t i = 0; i < frame.points.size(); ++i) {
    if (frame.points[i] && !frame.outlier[i] && !frame.points[i]->bad)
      kf->points[i] = frame.points[i];
  }
  kf->T_cam_world = frame.T_cam_world;
  kf->thumbnail = Thumbnail(frame.gray);
  ++piece_keyframes;
  return map->AddKeyFrame(std::move(kf));
}

bool SlamSystem::Impl::Initialize(Frame& cur) {
  const Features& f = *cur.features;
  auto restart = [&] {
    init_reference.reset();
    if (static_cast<int>(f.size()) >= options.init_min_matches) {
      init_reference = cur;
      init_prev_uv = f.un;
    }
  };
  if (!init_reference) {
    restart();
    return false;
  }
  const Features& r = *init_reference->features;
  // First a windowed search around each reference keypoint's last match: consecutive video
  // frames move little, and the window keeps far more matches than a global ratio test. When
  // those do not give a reconstruction (sparse frames that move a lot, periodic texture such as
  // tiles, where the window holds several look-alikes), a global ratio test keeps only the
  // distinctive features and is tried too.
  const std::vector<int> match12 = SearchForInitialization(r, f, &init_prev_uv, 100.0);
  std::vector<std::pair<int, int>> windowed;
  for (size_t i = 0; i < match12.size(); ++i) {
    if (match12[i] >= 0) windowed.emplace_back(static_cast<int>(i), match12[i]);
  }
  TwoViewOptions two_view;
  two_view.min_parallax_deg = options.init_min_parallax_deg;
  two_view.sigma_px = pyramid.noise_px;
  auto reconstruct =
      [&](const std::vector<std::pair<int, int>>& m) -> std::optional<TwoViewResult> {
    if (static_cast<int>(m.size()) < options.init_min_matches) return std::nullopt;
    std::vector<Eigen::Vector2d> uv1, uv2;
    for (const auto& [i, j] : m) {
      uv1.push_back(r.un[i]);
      uv2.push_back(f.un[j]);
    }
    const char* why_not = "";
    auto result = ReconstructTwoView(K, uv1, uv2, two_view, &why_not);
    if (!result && DebugLog()) {
      std::fprintf(stderr, "[init] frames %lu-%lu: %zu matches, %s\n",
                   (unsigned long)init_reference->id, (unsigned long)cur.id, m.size(), why_not);
    }
    return result;
  };
  std::vector<std::pair<int, int>> matches = windowed;
  std::optional<TwoViewResult> result = reconstruct(windowed);
  if (!result) {
    std::vector<std::pair<int, int>> global = MatchRatio(r.descriptors, f.descriptors, 0.8, 64);
    std::vector<float> angle_diff;
    for (const auto& [i, j] : global)
      angle_diff.push_back(r.keypoints[i].angle - f.keypoints[j].angle);
    std::vector<size_t> drop = RotationInconsistent(angle_diff);
    std::sort(drop.rbegin(), drop.rend());
    for (size_t k : drop) global.erase(global.begin() + static_cast<long>(k));
    result = reconstruct(global);
    if (result) {
      matches = std::move(global);
    } else if (static_cast<int>(std::max(windowed.size(), global.size())) <
               options.init_min_matches) {
      restart();  // too different from the reference: start again from this frame
      return false;
    }
  }
  if (!result) return false;
  if (DebugLog()) {
    const Eigen::AngleAxisd aa(result->T_cam2_cam1.linear());
    const Eigen::Vector3d t = result->T_cam2_cam1.translation();
    std::fprintf(stderr,
                 "[init] frames %lu-%lu: %s, rotation %.3f deg about (%.3f %.3f %.3f), t (%.3f "
                 "%.3f %.3f), parallax %.2f\n",
                 (unsigned long)init_reference->id, (unsigned long)cur.id,
                 result->used_homography ? "H" : "F", aa.angle() * 180 / M_PI, aa.axis().x(),
                 aa.axis().y(), aa.axis().z(), t.x(), t.y(), t.z(), result->median_parallax_deg);
  }

  // A continuation after a loss: the new start goes into this map where the bridge placed its
  // two frames; when it cannot be placed, into a new map (and say so).
  Isometry3 T_ref_world = Isometry3::Identity();
  double world_per_unit = 0;
  const bool place =
      continuing_map && PlaceInitialization(init_reference->id, cur.id, result->T_cam2_cam1,
                                            &T_ref_world, &world_per_unit);
  if (continuing_map && !place) {
    mapper->WaitIdle();
    SwitchToNewMap();
  }
  // The map: keyframe 0 (the reference) at the origin, keyframe 1 at the recovered pose.
  Frame ref = *init_reference;
  ref.Reset(r.size());
  ref.T_cam_world = Isometry3::Identity();
  cur.Reset(f.size());
  cur.T_cam_world = result->T_cam2_cam1;
  KeyFrame *kf0, *kf1;
  {
    std::lock_guard<std::mutex> lock(map->mutex);
    kf0 = MakeKeyFrame(ref);
    kf1 = MakeKeyFrame(cur);
    kf0->fixed = true;  // the gauge (of this start: a continuation has no point in common yet)
    if (!map->first) map->first = kf0;
    for (size_t m = 0; m < matches.size(); ++m) {
      if (!result->triangulated[m]) continue;
      auto p = std::make_shared<MapPoint>();
      p->id = map->next_point_id++;
      p->p_world = result->p_cam1[m];
      p->reference = kf0;
      p->first_keyframe_id = kf0->id;
      p->colour_bgr = r.colours_bgr[matches[m].first];
      map->points.insert(p);
      map->AddObservation(p, kf0, matches[m].first);
      map->AddObservation(p, kf1, matches[m].second);
      map->UpdatePointStatistics(p.get(), pyramid);
    }
    map->UpdateConnections(kf0);
    map->UpdateConnections(kf1);
  }
  BundleAdjustmentOptions ba;
  ba.iterations = 20;
  BundleAdjust(K, pyramid, map.get(), {kf0, kf1}, ba, nullptr);
  const double median_depth = kf0->MedianDepth();
  if (DebugLog()) {
    std::fprintf(stderr, "[init] after two-view BA: median depth %.3f, points %d\n", median_depth,
                 kf1->TrackedPoints(1));
  }
  if (!(median_depth > 0) || kf1->TrackedPoints(1) < options.init_min_points) {
    // A weak initial map: discard it and wait for a better pair.
    if (place) {
      std::lock_guard<std::mutex> lock(map->mutex);
      for (KeyFrame* kf : {kf1, kf0}) {
        for (const MapPointPtr& p : kf->points) {
          if (p) map->SetBad(p);
        }
        kf->fixed = false;
        map->SetKeyFrameBad(kf);
      }
      piece_keyframes = 0;
    } else {
      const uint32_t id = map->map_id;
      map = std::make_shared<internal::Map>();
      map->map_id = id;
      maps.back() = map;
    }
    init_reference.reset();
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(map->mutex);
    if (place) {
      // Into this map: world = T_ref_world^-1 applied to (the two views' units times the
      // bridged scale), with the scale of the baseline after the two-view bundle adjustment.
      const double s = world_per_unit * result->T_cam2_cam1.translation().norm() /
                       kf1->T_cam_world.translation().norm();
      kf1->T_cam_world.translation() *= s;
      kf1->T_cam_world = kf1->T_cam_world * T_ref_world;
      kf0->T_cam_world = T_ref_world;
      const Isometry3 T_world_ref = T_ref_world.inverse();
      for (const MapPointPtr& p : kf0->points) {  // every initial point (kf1 sees the same)
        if (p) p->p_world = T_world_ref * (s * p->p_world);
      }
    } else {
      // Scale: the first keyframe's median depth is 1 unit (DESIGN.md "Frames and equations").
      const double s = 1.0 / median_depth;
      kf1->T_cam_world.translation() *= s;
      for (const MapPointPtr& p : map->points) p->p_world *= s;
    }
    for (KeyFrame* kf : {kf0, kf1}) {
      for (const MapPointPtr& p : kf->points) {
        if (p) map->UpdatePointStatistics(p.get(), pyramid);
      }
    }
  }
  if (place) {
    if (DebugLog()) {
      std::fprintf(stderr, "[init] placed in map %u by the bridge (frames %lu, %lu)\n", map->map_id,
                   (unsigned long)ref.id, (unsigned long)cur.id);
    }
    std::lock_guard<std::mutex> lock(stats_mutex);
    ++stats.maps_continued;
  }
  continuing_map = false;
  bridged_T_cam_world.clear();
  cur.T_cam_world = kf1->T_cam_world;
  cur.Reset(f.size());
  for (size_t i = 0; i < kf1->points.size(); ++i) cur.points[i] = kf1->points[i];
  // The reference frame now has a pose: keyframe 0.
  records[ref.id].reference = kf0;
  records[ref.id].T_cam_ref = Isometry3::Identity();
  records[ref.id].map_id = map->map_id;
  reference_kf = kf1;
  last_keyframe_frame = cur.id;
  init_reference.reset();
  mapper->PublishSnapshot(*map);
  mapper->Push(map, kf1);
  return true;
}

int SlamSystem::Impl::OptimizeFramePose(Frame& cur) {
  std::vector<PoseObservation> obs;
  std::vector<int> index;
  const Features& f = *cur.features;
  for (size_t i = 0; i < cur.points.size(); ++i) {
    const MapPointPtr& p = cur.points[i];
    if (!p) continue;
    if (p->bad) {
      cur.points[i] = nullptr;
      continue;
    }
    obs.push_back({p->p_world, f.un[i], pyramid.inv_sigma2[f.keypoints[i].octave]});
    index.push_back(static_cast<int>(i));
  }
  std::vector<bool> outlier;
  const int inliers = OptimizePose(K, obs, PoseOptimizationOptions{}, &cur.T_cam_world, &outlier);
  for (size_t k = 0; k < index.size(); ++k) cur.outlier[index[k]] = outlier[k];
  return inliers;
}

// Keypoints of the frame matched to a map point.
static int MatchedPoints(const Frame& f) {
  return static_cast<int>(
      std::count_if(f.points.begin(), f.points.end(), [](const MapPointPtr& p) { return p; }));
}

// Drops the outliers of the last pose optimisation from the frame's matches.
static void DropOutliers(Frame& cur) {
  for (size_t i = 0; i < cur.points.size(); ++i) {
    if (cur.outlier[i]) {
      cur.points[i] = nullptr;
      cur.outlier[i] = false;
    }
  }
}

// Frames that come unevenly (a live camera drops frames while SLAM is busy; sparse video has
// gaps): when this frame's interval differs from the velocity's by more than this fraction, the
// velocity carried over this interval is a prediction too ...
constexpr double kUnevenIntervalFraction = 0.25;
// ... up to this many times the velocity's interval (further on, a stop is as likely as going on).
constexpr double kMaxVelocityStretch = 30;

bool SlamSystem::Impl::TrackWithMotionModel(Frame& cur) {
  if (!have_last) return false;
  // Predictions: no motion, constant velocity (ORB-SLAM's only one) and the velocity over this
  // frame's interval; the one whose pose optimisation keeps most inliers wins. On repetitive
  // texture (sand, tiles, road) a wrong prediction finds look-alike matches in its window that
  // confirm it, so none may be taken just because it found enough. Measured in docs/SLAM.md
  // ("Several predictions", "The velocity over this frame's time too").
  std::vector<Isometry3> predictions{last.T_cam_world};
  if (velocity_valid) {
    predictions.push_back(velocity * last.T_cam_world);
    const double ratio = velocity_dt_s > 0 ? (cur.t_s - last.t_s) / velocity_dt_s : 1;
    if (std::abs(ratio - 1) > kUnevenIntervalFraction && ratio > 0 && ratio < kMaxVelocityStretch) {
      predictions.push_back(ScaleMotion(velocity, ratio) * last.T_cam_world);
    }
  }
  return TrackFromPredictions(predictions, 10, cur);
}

bool SlamSystem::Impl::TrackFromPredictions(const std::vector<Isometry3>& predictions,
                                            int min_inliers, Frame& cur) {
  std::vector<ProjectionQuery> queries;
  const Features& lf = *last.features;
  for (size_t i = 0; i < last.points.size(); ++i) {
    const MapPointPtr& p = last.points[i];
    if (p && !p->bad && !last.outlier[i]) {
      queries.push_back({p, lf.keypoints[i].octave, lf.keypoints[i].angle});
    }
  }
  // The 15 then 30 px windows around a motion prediction cover a car at 10 Hz.
  return TrackFromPredictions(predictions, min_inliers, queries, 15.0, cur);
}

bool SlamSystem::Impl::TrackFromPredictions(const std::vector<Isometry3>& predictions,
                                            int min_inliers,
                                            const std::vector<ProjectionQuery>& queries,
                                            double radius_px, Frame& cur) {
  Frame best;
  int best_inliers = -1;
  for (const Isometry3& prediction : predictions) {
    Frame trial = cur;
    trial.T_cam_world = prediction;
    trial.Reset(cur.features->size());
    int n = SearchByProjection(K, pyramid, queries, radius_px, 0.9, true, &trial);
    if (n < 20) {
      trial.Reset(cur.features->size());
      n = SearchByProjection(K, pyramid, queries, 2 * radius_px, 0.9, true, &trial);
    }
    if (n < 20) continue;
    const int inliers = OptimizeFramePose(trial);
    DropOutliers(trial);
    if (inliers > best_inliers) {
      best_inliers = inliers;
      best = std::move(trial);
    }
  }
  if (best_inliers < min_inliers) return false;
  cur = std::move(best);
  return true;
}

// Matches a keyframe's mapped keypoints to a frame's keypoints by descriptor: (frame keypoint,
// keyframe keypoint) pairs. The ratio test is taken among the frame's keypoints (each map
// point's best against its second best match in the frame), not among the keyframe's mapped
// keypoints: on periodic texture (tiles, grating) a look-alike of a map point in the frame is
// what makes a match ambiguous, and a small train set of mapped keypoints hides it. Measured on
// SUBVO's tiled pool after a loss: a quarter of the matches were geometrically consistent the
// other way round.
static std::vector<std::pair<int, int>> MatchKeyFrame(const KeyFrame& kf, const Features& f,
                                                      double ratio) {
  std::vector<int> kp_index;
  cv::Mat query;
  for (size_t i = 0; i < kf.points.size(); ++i) {
    const MapPointPtr& p = kf.points[i];
    if (p && !p->bad) {
      kp_index.push_back(static_cast<int>(i));
      query.push_back(kf.features->descriptors.row(static_cast<int>(i)));
    }
  }
  std::vector<std::pair<int, int>> out;
  for (const auto& [qi, ti] : MatchRatio(query, f.descriptors, ratio, kDescriptorHigh)) {
    out.emplace_back(ti, kp_index[qi]);
  }
  return out;
}

bool SlamSystem::Impl::TrackReferenceKeyFrame(Frame& cur) {
  if (!reference_kf || reference_kf->bad || !have_last) return false;
  const auto matches = MatchKeyFrame(*reference_kf, *cur.features, 0.7);
  if (matches.size() < 15) return false;
  cur.Reset(cur.features->size());
  for (const auto& [fi, ki] : matches) cur.points[fi] = reference_kf->points[ki];
  cur.T_cam_world = last.T_cam_world;
  const int inliers = OptimizeFramePose(cur);
  DropOutliers(cur);
  return inliers >= 10;
}

void SlamSystem::Impl::AddPlaced(PlacedFrame f) {
  placed.push_back(std::move(f));
  while (placed.size() > 2) placed.pop_front();
}

std::optional<GapBridge::Placed> SlamSystem::Impl::PlaceByBridge(const Frame& cur) {
  if (!gap_bridge || placed.size() < 2) return std::nullopt;
  const BridgeFrame before{placed[0].id, placed[0].gray, PlacedPose(placed[0])};
  const BridgeFrame last_frame{placed[1].id, placed[1].gray, PlacedPose(placed[1])};
  const char* why = "";
  std::optional<GapBridge::Placed> placed_cur =
      gap_bridge->Locate(before, last_frame, cur.id, cur.feature_gray, &why);
  if (DebugLog()) {
    std::fprintf(stderr, "[bridge] frame %lu from frames %lu, %lu: %s\n", (unsigned long)cur.id,
                 (unsigned long)before.id, (unsigned long)last_frame.id, why);
  }
  if (!placed_cur) return std::nullopt;
  bridged_T_cam_world[cur.id] = placed_cur->T_cam_world;
  // Bounded: only a re-initialisation's two frames are looked up, and they are recent.
  while (bridged_T_cam_world.size() > 64) bridged_T_cam_world.erase(bridged_T_cam_world.begin());
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    ++stats.frames_bridged;
  }
  return placed_cur;
}

std::vector<ProjectionQuery> SlamSystem::Impl::LocalMapQueries() const {
  std::vector<ProjectionQuery> queries;
  std::set<const MapPoint*> seen;
  for (KeyFrame* kf : local_keyframes) {
    if (kf->bad) continue;
    for (const MapPointPtr& p : kf->points) {
      if (p && !p->bad && seen.insert(p.get()).second) queries.push_back({p});
    }
  }
  return queries;
}

// Narrow windows around a bridge's pose: it is good to a few pixels, and on tiles a wider window
// holds the next tile's look-alike (SUBVO, frame 78: 32 matches and 31 inliers at 3 px, 133 and
// 15 at 15).
constexpr double kBridgeWindowPx = 3.0;

void SlamSystem::Impl::CheckStepWithBridge(Frame& cur) {
  if (!gap_bridge) return;
  const double dt = cur.t_s - last.t_s;
  // A gap: longer than gap_check_s and than 1.5 times the video's interval before the last frame
  // (the input's, not the tracked frames': after a restart the map has no interval yet).
  const double dt_before = last.id > 0 ? records[last.id].t_s - records[last.id - 1].t_s : 0;
  const bool gap = dt >= options.gap_check_s && dt >= 1.5 * dt_before;
  // A jolt: the last frame's points found few matches around the chosen prediction, yet the
  // frame tracked (on periodic texture, look-alikes a period off then confirm a wrong step: SUBVO
  // frame 136, 20 of the last frame's 580 after the crawler had stopped and moved on).
  const bool jolt = MatchedPoints(cur) < options.check_min_support * MatchedPoints(last);
  if (!gap && !jolt) return;
  const std::optional<GapBridge::Placed> bridge = PlaceByBridge(cur);
  if (!bridge) return;
  const Isometry3& T_bridge = bridge->T_cam_world;
  // The step from the last frame, tracked and bridged: centres and rotations compared.
  const Eigen::Vector3d c_last = last.T_cam_world.inverse().translation();
  const Eigen::Vector3d step_tracked = cur.T_cam_world.inverse().translation() - c_last;
  const Eigen::Vector3d step_bridge = T_bridge.inverse().translation() - c_last;
  const double rot_deg =
      Eigen::AngleAxisd(cur.T_cam_world.linear() * T_bridge.linear().transpose()).angle() * 180 /
      M_PI;
  const double off = (step_tracked - step_bridge).norm() / std::max(step_bridge.norm(), 1e-12);
  // Only a pose from 3D points (PnP) overrules tracking: one from two-view geometry (2D only)
  // can be the wrong decomposition (SUBVO frame 35: a homography's, 19 deg off, taken, and the
  // map's scale then fell to a fifth).
  const bool disagree = bridge->by_pnp && (off > options.gap_check_max_step_error || rot_deg > 2.0);
  if (DebugLog()) {
    std::fprintf(stderr,
                 "[check] frame %lu (%s, %.1f s): tracked step off the bridge's by %.0f %%, %.1f "
                 "deg%s\n",
                 (unsigned long)cur.id, gap ? "gap" : "jolt", dt, 100 * off, rot_deg,
                 disagree ? ": matching around the bridge's pose" : "");
  }
  if (!disagree) return;
  Frame trial = cur;
  if (TrackFromPredictions({T_bridge}, options.min_tracked_inliers, LocalMapQueries(),
                           kBridgeWindowPx, trial)) {
    cur = std::move(trial);
    std::lock_guard<std::mutex> lock(stats_mutex);
    ++stats.gap_steps_corrected;
  } else if (DebugLog()) {
    std::fprintf(stderr, "[check]   the local map does not hold there: the tracked pose kept\n");
  }
}

bool SlamSystem::Impl::BridgeGap(Frame& cur) {
  const std::optional<GapBridge::Placed> bridge = PlaceByBridge(cur);
  if (!bridge) return false;
  const bool ok =
      TrackFromPredictions({bridge->T_cam_world}, 20, LocalMapQueries(), kBridgeWindowPx, cur);
  if (DebugLog()) std::fprintf(stderr, "[bridge]   matched by projection: %d\n", ok ? 1 : 0);
  // Not matched (the view has moved on to ground the map has no points for): the frame still
  // links the chain to the next one.
  if (!ok) AddPlaced({cur.id, cur.feature_gray, nullptr, bridge->T_cam_world});
  return ok;
}

bool SlamSystem::Impl::PlaceInitialization(uint64_t ref_id, uint64_t cur_id,
                                           const Isometry3& T_cur_ref, Isometry3* T_ref_world,
                                           double* world_per_unit) const {
  const auto ref = bridged_T_cam_world.find(ref_id);
  const auto cur = bridged_T_cam_world.find(cur_id);
  if (ref == bridged_T_cam_world.end() || cur == bridged_T_cam_world.end()) return false;
  // The second camera's centre in the first camera's frame: by the bridge (world units) and by
  // the two views (their units); the directions must agree.
  const Eigen::Vector3d c_bridge = ref->second * cur->second.inverse().translation();
  const Eigen::Vector3d c_views = T_cur_ref.inverse().translation();
  const double cos_angle = c_bridge.normalized().dot(c_views.normalized());
  const bool agree = c_bridge.norm() > 0 && c_views.norm() > 0 &&
                     cos_angle > std::cos(options.bridge_max_direction_deg * M_PI / 180);
  if (DebugLog()) {
    std::fprintf(stderr, "[init] frames %lu-%lu by the bridge: baseline %.4f, direction %.1f deg\n",
                 (unsigned long)ref_id, (unsigned long)cur_id, c_bridge.norm(),
                 std::acos(std::clamp(cos_angle, -1.0, 1.0)) * 180 / M_PI);
  }
  if (!agree) return false;
  *T_ref_world = ref->second;
  *world_per_unit = c_bridge.norm() / c_views.norm();
  return true;
}

bool SlamSystem::Impl::Relocalize(Frame& cur) {
  const cv::Mat thumbnail = Thumbnail(cur.gray);
  std::vector<std::pair<double, KeyFrame*>> candidates;
  for (KeyFrame* kf : map->GoodKeyFrames()) {
    if (kf->thumbnail.empty()) continue;
    candidates.emplace_back(cv::norm(kf->thumbnail, thumbnail, cv::NORM_L2SQR), kf);
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  if (candidates.size() > static_cast<size_t>(options.reloc_candidates)) {
    candidates.resize(options.reloc_candidates);
  }
  const Features& f = *cur.features;
  for (const auto& [score, kf] : candidates) {
    (void)score;
    const auto matches = MatchKeyFrame(*kf, f, 0.75);
    if (DebugLog()) {
      std::fprintf(stderr, "[reloc] frame %lu: keyframe %lu (frame %lu): %zu matches\n",
                   (unsigned long)cur.id, (unsigned long)kf->id, (unsigned long)kf->frame_id,
                   matches.size());
    }
    if (matches.size() < 15) continue;
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (const auto& [fi, ki] : matches) {
      const Eigen::Vector3d& p = kf->points[ki]->p_world;
      object.emplace_back(p.x(), p.y(), p.z());
      image.emplace_back(f.un[fi].x(), f.un[fi].y());
    }
    const cv::Matx33d cv_k(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
    cv::Mat rvec, tvec;
    std::vector<int> inliers;
    const bool solved =
        cv::solvePnPRansac(object, image, cv_k, cv::noArray(), rvec, tvec, false, 300,
                           4.0 * pyramid.noise_px, 0.99, inliers, cv::SOLVEPNP_EPNP);
    if (DebugLog()) {
      std::fprintf(stderr, "[reloc]   PnP %s, %zu inliers\n", solved ? "solved" : "failed",
                   inliers.size());
    }
    if (!solved || inliers.size() < 12) continue;
    cur.Reset(f.size());
    cur.T_cam_world = IsometryFromCv(rvec, tvec);
    for (int k : inliers) cur.points[matches[k].first] = kf->points[matches[k].second];
    int good = OptimizeFramePose(cur);
    DropOutliers(cur);
    if (DebugLog()) {
      std::fprintf(stderr, "[reloc]   PnP inliers %zu, after pose optimisation %d\n",
                   inliers.size(), good);
    }
    if (good < 10) continue;
    if (good < options.min_reloc_inliers) {
      // A guided search in the candidate's neighbourhood for more matches.
      std::vector<ProjectionQuery> queries;
      std::set<MapPoint*> have;
      for (const auto& p : cur.points) {
        if (p) have.insert(p.get());
      }
      std::vector<KeyFrame*> near = kf->BestCovisible(10);
      near.push_back(kf);
      for (KeyFrame* n : near) {
        for (const auto& p : n->points) {
          if (p && !p->bad && have.insert(p.get()).second) queries.push_back({p});
        }
      }
      SearchByProjection(K, pyramid, queries, 10.0, 0.9, false, &cur);
      good = OptimizeFramePose(cur);
      DropOutliers(cur);
    }
    if (DebugLog()) std::fprintf(stderr, "[reloc]   after guided search %d\n", good);
    if (good >= options.min_reloc_inliers) {
      reference_kf = kf;
      return true;
    }
  }
  return false;
}

int SlamSystem::Impl::TrackLocalMap(Frame& cur, bool just_relocalized) {
  // Local keyframes: those sharing points with the frame, and their best neighbours.
  KeyFrameWeights counts;
  for (const auto& p : cur.points) {
    if (!p || p->bad) continue;
    for (const auto& [kf, index] : p->observations) {
      (void)index;
      ++counts[kf];
    }
  }
  if (counts.empty()) return 0;
  local_keyframes.clear();
  std::set<KeyFrame*> in_local;
  KeyFrame* best = nullptr;
  int best_count = 0;
  for (const auto& [kf, n] : counts) {
    if (kf->bad) continue;
    if (n > best_count) best_count = n, best = kf;
    local_keyframes.push_back(kf);
    in_local.insert(kf);
  }
  const size_t direct = local_keyframes.size();
  for (size_t i = 0; i < direct && local_keyframes.size() < 80; ++i) {
    for (KeyFrame* n : local_keyframes[i]->BestCovisible(10)) {
      if (in_local.insert(n).second) local_keyframes.push_back(n);
    }
  }
  if (best) reference_kf = best;
  // Local points not matched yet, projected into the frame.
  int before = 0;
  for (const auto& p : cur.points) {
    if (p) {
      p->local_map_frame = cur.id;
      ++p->visible;
      ++before;
    }
  }
  std::vector<ProjectionQuery> queries;
  const Eigen::Vector3d centre = cur.Centre();
  for (KeyFrame* kf : local_keyframes) {
    for (const auto& p : kf->points) {
      if (!p || p->bad || p->local_map_frame == cur.id) continue;
      p->local_map_frame = cur.id;
      const Eigen::Vector3d pc = cur.T_cam_world * p->p_world;
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d uv = K.Project(pc);
      if (uv.x() < 0 || uv.y() < 0 || uv.x() >= K.width || uv.y() >= K.height) continue;
      const Eigen::Vector3d po = p->p_world - centre;
      const double dist = po.norm();
      if (dist < 0.8 * p->min_distance || dist > 1.2 * p->max_distance) continue;
      const double view_cos = po.dot(p->normal) / dist;
      if (view_cos < 0.5) continue;
      ++p->visible;
      ProjectionQuery q{p};
      q.radius_factor = view_cos > 0.998 ? 2.5 : 4.0;
      queries.push_back(q);
    }
  }

  const int found =
      SearchByProjection(K, pyramid, queries, just_relocalized ? 2.0 : 1.0, 0.8, false, &cur);

  const int inliers = OptimizeFramePose(cur);
  const bool debug = DebugLog();
  if (debug) {
    std::fprintf(
        stderr, "[tracking] frame %lu: local kfs %zu, had %d, queries %zu, found %d, inliers %d\n",
        (unsigned long)cur.id, local_keyframes.size(), before, queries.size(), found, inliers);
  }
  for (size_t i = 0; i < cur.points.size(); ++i) {
    if (cur.points[i] && !cur.outlier[i]) ++cur.points[i]->found;
  }
  DropOutliers(cur);
  return inliers;
}

bool SlamSystem::Impl::NeedKeyFrame(const Frame& cur, int tracked) const {
  const size_t n_kfs = map->good_keyframes;
  if (cur.id < last_reloc_frame + keyframe_interval &&
      n_kfs > static_cast<size_t>(keyframe_interval)) {
    return false;
  }
  // A young map, or a map's young continuation (ContinueMap), has points seen twice only.
  const int min_obs = std::min<size_t>(n_kfs, piece_keyframes) <= 2 ? 2 : 3;
  const int ref_points = reference_kf ? reference_kf->TrackedPoints(min_obs) : 0;
  const bool idle = mapper->Idle();
  const bool c1a = cur.id >= last_keyframe_frame + keyframe_interval;
  const bool c1b = idle;
  const bool c2 = tracked < options.keyframe_tracked_ratio * ref_points && tracked > 15;
  if (DebugLog()) {
    std::fprintf(
        stderr, "[keyframe?] frame %lu: tracked %d, reference kf %lu has %d, idle %d, c1a %d\n",
        (unsigned long)cur.id, tracked, reference_kf ? (unsigned long)reference_kf->id : 0ul,
        ref_points, idle ? 1 : 0, c1a ? 1 : 0);
  }
  if (!((c1a || c1b) && c2)) return false;
  if (idle) return true;
  // Monocular (ORB-SLAM): while mapping is busy, stop its bundle adjustment and insert the
  // keyframe at the next frame instead of queueing; a queue would skip BA for every keyframe.
  mapper->InterruptBundleAdjustment();
  return false;
}

SlamSystem::SlamSystem(const Calibration& calibration, const SlamOptions& options)
    : impl_(std::make_unique<Impl>(calibration, options)) {
  options.Check();
  Impl& s = *impl_;
  const int w = calibration.K.width, h = calibration.K.height;
  if (w <= 0 || h <= 0)
    throw InputError("calibration '" + calibration.path + "' has no image size");
  internal::OrbOptions orb;
  const double area_scale = static_cast<double>(w) * h / (640.0 * 480.0);
  orb.features =
      std::clamp(static_cast<int>(std::lround(options.features * area_scale)), 500, 3000);
  orb.levels = options.pyramid_levels;
  orb.scale_factor = options.scale_factor;
  orb.fast_threshold = options.fast_threshold;
  orb.fast_min_threshold = options.fast_min_threshold;
  orb.clahe_clip_limit = options.contrast_clip_limit;
  orb.clahe_tiles = options.contrast_tiles;
  orb.clahe_max_strong_cells = options.contrast_max_strong_cells;
  s.extractor = std::make_unique<OrbExtractor>(orb, calibration);
  s.pyramid = ScalePyramid::Make(
      options.pyramid_levels, options.scale_factor,
      options.keypoint_noise_px > 0 ? options.keypoint_noise_px : std::max(1.0, w / 640.0));
  if (!options.mask_path.empty()) {
    s.mask = cv::imread(options.mask_path, cv::IMREAD_GRAYSCALE);
    if (s.mask.empty()) throw InputError("cannot read mask image '" + options.mask_path + "'");
    if (s.mask.cols != w || s.mask.rows != h) {
      throw InputError("mask '" + options.mask_path + "' is " + std::to_string(s.mask.cols) + "x" +
                       std::to_string(s.mask.rows) + " but the calibration says " +
                       std::to_string(w) + "x" + std::to_string(h));
    }
  }
  const double fps = calibration.fps > 0 ? calibration.fps : 30.0;
  s.frame_period_s = 1.0 / fps;
  s.keyframe_interval = options.keyframe_max_interval > 0
                            ? options.keyframe_max_interval
                            : std::max(1, static_cast<int>(std::lround(fps)));
  if (options.bridge_gaps) {
    s.gap_bridge = std::make_unique<GapBridge>(calibration, s.mask, GapBridgeOptions{});
  }
  s.mapper = std::make_unique<LocalMapper>(s.K, s.pyramid, options);
  s.StartNewMap();
}

SlamSystem::~SlamSystem() = default;

FrameResult SlamSystem::Track(const cv::Mat& image, double t_s) {
  Impl& s = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  double mapping_wait_ms = 0;  // of it, waiting for mapping (not tracking)
  // The video clock against the wall clock, from the first frame (and again after a jump back).
  if (!s.clock_started || t_s < s.clock_last_t_s) {
    s.clock_started = true;
    s.clock_wall = t0;
    s.clock_t_s = t_s;
  }
  s.clock_last_t_s = t_s;
  cv::Mat gray, bgr;
  if (image.channels() == 3) {
    bgr = image;
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  } else {
    gray = image;
  }
  Frame cur;
  cur.id = s.frame_count++;
  cur.t_s = t_s;
  // The gap bridge's AKAZE looks at the image the ORB features came from: in dim water the
  // equalised one (the raw one gave the synthetic dives too few blobs to match at all).
  cur.features = s.extractor->Extract(gray, bgr, s.mask, &cur.feature_gray);
  cur.gray = gray;
  cur.Reset(cur.features->size());
  s.records.push_back({t_s, s.map->map_id, nullptr, Isometry3::Identity()});

  FrameResult result;
  result.frame_index = cur.id;
  result.t_s = t_s;
  bool ok = false;
  int tracked = 0;
  // The frame's pose relative to its reference keyframe, taken under the map lock together with
  // the tracking that produced it: the mapping thread may move the keyframe right after.
  Isometry3 T_cam_ref = Isometry3::Identity();  // initialisation: the frame is keyframe 1
  if (s.state == TrackingState::kInitializing) {
    if (s.continuing_map) {
      std::lock_guard<std::mutex> lock(s.map->mutex);
      if (const std::optional<GapBridge::Placed> bridge = s.PlaceByBridge(cur)) {
        s.AddPlaced({cur.id, cur.feature_gray, nullptr, bridge->T_cam_world});
      }
    }
    ok = s.Initialize(cur);
    if (ok) {
      tracked = MatchedPoints(cur);
      result.new_map = s.announce_new_map;
      s.announce_new_map = false;
      s.state = TrackingState::kTracking;
      result.keyframe = true;
    }
    result.state = ok ? TrackingState::kTracking : TrackingState::kInitializing;
  } else {
    bool keyframe = false;
    {
      std::lock_guard<std::mutex> lock(s.map->mutex);
      bool relocalized = false;
      bool bridged = false;  // placed by the gap bridge: geometrically verified already
      // Bundle adjustment may have moved the map since: the last frame moves with its keyframe
      // (ORB-SLAM's UpdateLastFrame).
      if (s.have_last && s.last_reference) {
        s.last.T_cam_world = s.T_last_ref * s.last_reference->CurrentPose();
        // The velocity from the two frames' current poses: a pose that tracking got slightly
        // wrong and bundle adjustment has since corrected must not be extrapolated, or on
        // repetitive texture (sand, tiles) the biased window finds look-alike matches that
        // confirm the error and tracking drifts away.
        // A culled reference keyframe follows its parent (CurrentPose), as the last frame does.
        if (s.velocity_valid && s.prev_reference) {
          s.velocity =
              s.last.T_cam_world * (s.T_prev_ref * s.prev_reference->CurrentPose()).inverse();
        }
      }
      if (s.state == TrackingState::kLost) {
        bridged = s.BridgeGap(cur);
        ok = bridged || s.Relocalize(cur);
        relocalized = ok;
      } else {
        ok = s.TrackWithMotionModel(cur) || s.TrackReferenceKeyFrame(cur);
        if (ok) s.CheckStepWithBridge(cur);
        if (!ok) ok = bridged = s.BridgeGap(cur);
      }
      if (ok) {
        // Placed by relocalisation's PnP: ORB-SLAM's wider search and stricter bar.
        const bool by_reloc = relocalized && !bridged;
        tracked = s.TrackLocalMap(cur, by_reloc);
        ok = tracked >= (by_reloc ? s.options.min_reloc_inliers : s.options.min_tracked_inliers);
      }
      if (ok) {
        if (relocalized) s.last_reloc_frame = cur.id;
        s.state = relocalized ? TrackingState::kRelocalized : TrackingState::kTracking;
        if (s.have_last) {
          s.velocity = cur.T_cam_world * s.last.T_cam_world.inverse();
          s.velocity_dt_s = cur.t_s - s.last.t_s;
          s.velocity_valid = !relocalized;
        }
        s.lost_since_t_s = -1;
        s.bridged_T_cam_world.clear();
        T_cam_ref = cur.T_cam_world * s.reference_kf->T_cam_world.inverse();
        if (s.NeedKeyFrame(cur, tracked)) {
          KeyFrame* kf = s.MakeKeyFrame(cur);
          s.reference_kf = kf;
          T_cam_ref = Isometry3::Identity();
          s.last_keyframe_frame = cur.id;
          s.mapper->Push(s.map, kf);
          keyframe = true;
        }
      } else {
        if (s.state != TrackingState::kLost) s.lost_since_t_s = t_s, s.lost_since_frame = cur.id;
        s.state = TrackingState::kLost;
        s.velocity_valid = false;
      }
    }
    result.state = s.state;
    result.keyframe = keyframe;
    size_t n_kfs = 0;
    {
      std::lock_guard<std::mutex> lock(s.map->mutex);
      n_kfs = s.map->good_keyframes;
    }
    if (keyframe && s.options.sync_mapping) s.mapper->WaitIdle();
    // Live, a new keyframe waits for mapping as far as the video clock allows: while tracking is
    // less than `mapping_wait_frames` frame periods behind it. The next frames then track
    // against the keyframe's new points, refined. Without it, at 30 fps tracking ran two
    // keyframes ahead of mapping through the lawnmower's turns, made keyframes at poses nobody
    // had refined, and drifted (2-5 % ATE against 0.3 %; docs/SLAM.md, Speed).
    if (keyframe && !s.options.sync_mapping && s.options.mapping_wait_frames > 0) {
      const double lag_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - s.clock_wall).count() -
          (t_s - s.clock_t_s);
      const double max_wait_s = s.options.mapping_wait_frames * s.frame_period_s;
      const double budget_s = max_wait_s - std::max(0.0, lag_s);  // ahead of the clock: the max
      if (budget_s > 0) {
        const auto w0 = std::chrono::steady_clock::now();
        s.mapper->WaitIdleFor(budget_s);
        mapping_wait_ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0)
                .count();
      }
    }
    if (!ok) {
      // A young map lost at once was a bad start; an older one waits for relocalisation.
      if (std::min<size_t>(n_kfs, s.piece_keyframes) <= 3 ||
          (t_s - s.lost_since_t_s > s.options.lost_new_map_s &&
           cur.id - s.lost_since_frame >= static_cast<uint64_t>(s.options.lost_new_map_frames))) {
        s.mapper->WaitIdle();
        if (s.bridged_T_cam_world.count(cur.id)) {
          s.ContinueMap();  // the bridge still follows the camera: initialise again in this map
        } else {
          s.StartNewMap();
        }
      }
    }
  }
  if (ok) {
    result.has_pose = true;
    result.T_world_cam = cur.T_cam_world.inverse();
    result.tracked_points = tracked;
    for (const auto& p : cur.points) {
      if (p) result.point_ids.push_back(p->id);
    }
    FrameRecord& rec = s.records.back();
    rec.map_id = s.map->map_id;
    rec.reference = s.reference_kf;
    rec.T_cam_ref = T_cam_ref;
    s.AddPlaced({cur.id, cur.feature_gray, s.reference_kf, T_cam_ref});
    s.last = cur;
    s.have_last = true;
    s.prev_reference = s.last_reference;
    s.T_prev_ref = s.T_last_ref;
    s.last_reference = s.reference_kf;
    s.T_last_ref = rec.T_cam_ref;
    if (result.keyframe && s.options.sync_mapping) s.mapper->WaitIdle();
  }
  result.map_id = s.map->map_id;
  result.track_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() -
      mapping_wait_ms;
  {
    std::lock_guard<std::mutex> lock(s.stats_mutex);
    ++s.stats.frames;
    switch (result.state) {
      case TrackingState::kInitializing:
        ++s.stats.initializing;
        break;
      case TrackingState::kTracking:
        ++s.stats.tracking;
        break;
      case TrackingState::kLost:
        ++s.stats.lost;
        break;
      case TrackingState::kRelocalized:
        ++s.stats.relocalized;
        break;
    }
    if (result.keyframe) ++s.stats.keyframes_made;
    if (cur.features && cur.features->equalised) ++s.stats.frames_equalised;
    s.track_ms.push_back(result.track_ms);
  }
  return result;
}

std::shared_ptr<const MapSnapshot> SlamSystem::Map() const {
  auto snap = impl_->mapper->LatestSnapshot();
  return snap ? snap : impl_->empty_snapshot;
}

SlamStats SlamSystem::Stats() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  SlamStats out = impl_->stats;
  out.local_ba_runs = impl_->mapper->bundle_adjustments();
  out.keyframes_culled = impl_->mapper->keyframes_culled();
  if (!impl_->track_ms.empty()) {
    std::vector<double> v = impl_->track_ms;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    out.median_track_ms = v[v.size() / 2];
  }
  return out;
}

void SlamSystem::Flush() { impl_->mapper->WaitIdle(); }

std::vector<std::vector<StampedPose>> SlamSystem::FinalTrajectories() const {
  const Impl& s = *impl_;
  s.mapper->WaitIdle();
  std::vector<std::vector<StampedPose>> out(s.maps.size());
  for (size_t id = 0; id < s.maps.size(); ++id) {
    std::lock_guard<std::mutex> lock(s.maps[id]->mutex);
    for (const FrameRecord& r : s.records) {
      if (!r.reference || r.map_id != id) continue;
      const Isometry3 T_cam_world = r.T_cam_ref * r.reference->CurrentPose();
      out[id].push_back({r.t_s, T_cam_world.inverse()});
    }
  }
  return out;
}

std::vector<StampedPose> SlamSystem::FinalTrajectory() const {
  std::vector<std::vector<StampedPose>> maps = FinalTrajectories();
  if (maps.empty()) return {};
  // The first of the largest (max_element keeps the first of equals).
  return std::move(*std::max_element(
      maps.begin(), maps.end(), [](const auto& a, const auto& b) { return a.size() < b.size(); }));
}

}  // namespace egoexo::slam
