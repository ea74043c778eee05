// SlamSystem::TrackWithPose: ORB points mapped along a trajectory that another system estimated
// (an ORB-SLAM3 CameraTrajectory.txt, a visual-inertial SLAM, the synthetic dive's truth), so that
// the ground (egoexo_ground) has points to fit where the views take someone else's poses. The
// same features, keyframe choice, triangulation, fusion and bundle adjustment as our SLAM; what
// differs: no pose is estimated, every keyframe is fixed, and a keyframe is also triangulated
// with the keyframes just before it in time (KeyFrame::pose_given).
#include <algorithm>
#include <chrono>

#include "slam_system_impl.h"

namespace egoexo::slam {

bool SlamSystem::Impl::NeedKeyFrameAtPose(const Frame& cur, int tracked) const {
  if (map->keyframes.empty()) return true;
  // Nothing (or almost nothing) to track: a new map, or the view has moved on to new ground.
  // Keyframes a third of the keyframe interval apart then give the next points their baseline.
  constexpr int kFewTracked = 15;  // NeedKeyFrame's floor under its tracked-ratio test
  if (map->points.empty() || tracked <= kFewTracked) {
    // Not while mapping has a keyframe queued (live): a featureless stretch would queue one a
    // third of a second for as long as it lasts, and skip their fusion and bundle adjustment.
    return cur.id >= last_keyframe_frame + std::max(1, keyframe_interval / 3) &&
           mapper->QueueSize() == 0;
  }
  return NeedKeyFrame(cur, tracked);
}

FrameResult SlamSystem::TrackWithPose(const cv::Mat& image, double t_s,
                                      const Isometry3& T_world_cam) {
  Impl& s = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  Frame cur = s.NewFrame(image, t_s);
  cur.T_cam_world = T_world_cam.inverse();
  FrameResult result;
  result.frame_index = cur.id;
  result.t_s = t_s;
  result.state = TrackingState::kTracking;
  s.state = TrackingState::kTracking;
  int tracked = 0;
  bool keyframe = false;
  {
    std::lock_guard<std::mutex> lock(s.map->mutex);
    if (!s.map->keyframes.empty()) {
      // The last frame's points where the given pose puts them (the motion model's windows),
      // else the reference keyframe's; then the local map, as tracking does.
      std::vector<ProjectionQuery> queries;
      if (s.have_last) queries = SeenPointQueries(s.last.points, *s.last.features);
      if (queries.empty() && s.reference_kf)
        queries = SeenPointQueries(s.reference_kf->points, *s.reference_kf->features);
      if (SearchByProjection(s.K, s.pyramid, queries, 15.0, 0.9, true, &cur) < 20) {
        cur.Reset(cur.features->size());
        SearchByProjection(s.K, s.pyramid, queries, 30.0, 0.9, true, &cur);
      }
      s.ClassifyAtPose(cur);
      DropOutliers(cur);
      tracked = MatchedPoints(cur) > 0 ? s.TrackLocalMap(cur, false, /*optimise_pose=*/false) : 0;
    }
    keyframe = s.NeedKeyFrameAtPose(cur, tracked);
    if (keyframe) {
      KeyFrame* kf = s.MakeKeyFrame(cur);
      kf->fixed = true;
      kf->pose_given = true;
      s.reference_kf = kf;
      s.last_keyframe_frame = cur.id;
      s.mapper->Push(s.map, kf);
    }
    FrameRecord& rec = s.records.back();
    rec.map_id = s.map->map_id;
    rec.reference = s.reference_kf;
    rec.T_cam_ref = cur.T_cam_world * s.reference_kf->T_cam_world.inverse();
  }
  if (keyframe && s.options.sync_mapping) s.mapper->WaitIdle();
  result.keyframe = keyframe;
  result.has_pose = true;
  result.T_world_cam = T_world_cam;
  result.tracked_points = tracked;
  for (const auto& p : cur.points) {
    if (p) result.point_ids.push_back(p->id);
  }
  result.map_id = s.map->map_id;
  s.last = cur;
  s.have_last = true;
  result.track_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  s.Count(cur, result);
  return result;
}

}  // namespace egoexo::slam
