#include "egoexo/ground/slam_input.h"

#include <unordered_map>

namespace egoexo::ground {

std::optional<GroundInput> KeyframeInput(const slam::MapSnapshot* map, const slam::FrameResult& r,
                                         const cv::Mat& image_bgr) {
  if (!map || map->map_id != r.map_id || !r.has_pose) return std::nullopt;
  const slam::KeyFrameInfo* kf = nullptr;
  for (const auto& k : map->keyframes) {
    if (k.frame_index == r.frame_index) kf = &k;
  }
  // Live SLAM inserts the keyframe on its mapping thread, after Track() returned: until then
  // the frame's own pose and tracked points stand in (the map's points are already there).
  std::unordered_map<uint64_t, const slam::MapPointInfo*> by_id;
  by_id.reserve(map->points.size());
  for (const auto& p : map->points) by_id[p.id] = &p;
  GroundInput in;
  in.frame_index = r.frame_index;
  in.map_id = r.map_id;
  in.t_s = r.t_s;
  in.image_bgr = image_bgr;
  in.T_world_cam = kf ? kf->T_world_cam : r.T_world_cam;
  for (uint64_t id : kf ? kf->point_ids : r.point_ids) {
    if (const auto it = by_id.find(id); it != by_id.end())
      in.points.push_back({id, it->second->p_world, it->second->observations});
  }
  return in;
}

}  // namespace egoexo::ground
