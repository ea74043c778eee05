// The two-view start of a map (homography or fundamental matrix, as ORB-SLAM; docs/SLAM.md,
// "Initialisation"), and the Sim(3) that places a restart after a bridged loss into the map it
// continues.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>

#include "bundle_adjustment.h"
#include "geometry.h"
#include "slam_system_impl.h"

namespace egoexo::slam {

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
      // Scale: the first keyframe's median depth is 1 unit (docs/ARCHITECTURE.md "Frames and
      // equations").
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

}  // namespace egoexo::slam
