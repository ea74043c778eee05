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
#include "slam_system_impl.h"

namespace egoexo::slam {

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
  if (bridge_failures_before_backoff < 1) fail("bridge_failures_before_backoff must be >= 1");
  if (bridge_max_retry_frames < 1) fail("bridge_max_retry_frames must be >= 1");
  if (!(gap_check_s > 0)) fail("gap_check_s must be > 0");
  if (!(gap_check_max_step_error > 0)) fail("gap_check_max_step_error must be > 0");
  if (!(check_min_support >= 0 && check_min_support <= 1))
    fail("check_min_support must be in [0, 1]");
}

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
  Frame cur = s.NewFrame(image, t_s);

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
  s.Count(cur, result);
  return result;
}

Frame SlamSystem::Impl::NewFrame(const cv::Mat& image, double t_s) {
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
  cur.id = frame_count++;
  cur.t_s = t_s;
  // The gap bridge's AKAZE looks at the image the ORB features came from: in dim water the
  // equalised one (the raw one gave the synthetic dives too few blobs to match at all).
  cur.features = extractor->Extract(gray, bgr, mask, &cur.feature_gray);
  cur.gray = gray;
  cur.Reset(cur.features->size());
  records.push_back({t_s, map->map_id, nullptr, Isometry3::Identity()});
  return cur;
}

void SlamSystem::Impl::Count(const Frame& cur, const FrameResult& result) {
  Impl& s = *this;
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
