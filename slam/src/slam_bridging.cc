// The AKAZE gap bridge (gap_bridge.h) in tracking: frames placed while tracking is lost, tracked
// steps checked after a gap or a jolt, and the restart that continues the map it was lost in
// (docs/SLAM.md, "Across gaps").

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "geometry.h"
#include "slam_system_impl.h"

namespace egoexo::slam {

void SlamSystem::Impl::ContinueMap() {
  continuing_map = true;
  ResetTracking();
}

void SlamSystem::Impl::AddPlaced(PlacedFrame f) {
  placed.push_back(std::move(f));
  while (placed.size() > 2) placed.pop_front();
}

int SlamSystem::Impl::BridgeFailuresInARow() const {
  return placed.back().id == bridge_failures_from ? bridge_failures : 0;  // a new pair: none
}

bool SlamSystem::Impl::BridgeBackingOff(uint64_t frame_id) const {
  const int over = BridgeFailuresInARow() - options.bridge_failures_before_backoff;
  if (over < 0) return false;
  const uint64_t wait = std::min<uint64_t>(uint64_t{1} << std::min(over + 1, 30),
                                           static_cast<uint64_t>(options.bridge_max_retry_frames));
  return frame_id < bridge_last_try + wait;
}

std::optional<GapBridge::Placed> SlamSystem::Impl::PlaceByBridge(const Frame& cur) {
  if (!gap_bridge || placed.size() < 2 || BridgeBackingOff(cur.id)) return std::nullopt;
  const BridgeFrame before{placed[0].id, placed[0].gray, PlacedPose(placed[0])};
  const BridgeFrame last_frame{placed[1].id, placed[1].gray, PlacedPose(placed[1])};
  const char* why = "";
  std::optional<GapBridge::Placed> placed_cur =
      gap_bridge->Locate(before, last_frame, cur.id, cur.feature_gray, &why);
  if (DebugLog()) {
    std::fprintf(stderr, "[bridge] frame %lu from frames %lu, %lu: %s\n", (unsigned long)cur.id,
                 (unsigned long)before.id, (unsigned long)last_frame.id, why);
  }
  bridge_last_try = cur.id;
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    ++stats.bridge_attempts;
    if (placed_cur) ++stats.frames_bridged;
  }
  bridge_failures = placed_cur ? 0 : BridgeFailuresInARow() + 1;
  bridge_failures_from = last_frame.id;
  if (!placed_cur) return std::nullopt;
  bridged_T_cam_world[cur.id] = placed_cur->T_cam_world;
  // Bounded: only a re-initialisation's two frames are looked up, and they are recent.
  while (bridged_T_cam_world.size() > 64) bridged_T_cam_world.erase(bridged_T_cam_world.begin());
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

}  // namespace egoexo::slam
