#include "scene_message.h"

#include <cmath>

namespace egoexo::server {
namespace {

proto::SceneSummary::Ground SummarizeGround(const ground::GroundSnapshot& g) {
  proto::SceneSummary::Ground out;
  out.keyframes = g.summary.frames;
  out.tiles = static_cast<int>(g.tiles.size());
  out.triangles = g.triangles;
  out.memory_mb = g.memory_bytes / 1048576.0;
  out.metrics = {
      g.last.success,    g.last.inlier_fraction,  g.last.rmse_u,     g.last.normal_drift_deg,
      g.last.altitude_u, g.last.altitude_drift_u, g.last.candidates, g.last.ms};
  out.summary = {g.summary.success_rate,     g.summary.inlier_fraction,  g.summary.rmse_u,
                 g.summary.normal_drift_deg, g.summary.altitude_drift_u, g.summary.median_ms};
  return out;
}

}  // namespace

proto::SceneSummary SummarizeScene(const SceneState& state, int clients,
                                   std::vector<std::pair<std::string, double>> stats) {
  proto::SceneSummary s;
  s.version = state.version;
  s.capture_time_ns = state.capture_time_ns;
  const Eigen::Vector3d p = state.T_world_body.translation();
  const Eigen::Quaterniond q(state.T_world_body.linear());
  s.rov_position_world = {p.x(), p.y(), p.z()};
  s.rov_orientation_world = {q.x(), q.y(), q.z(), q.w()};
  // Heading: the body's x axis about world z, from world x towards world y (degrees).
  const Eigen::Vector3d x_body = state.T_world_body.linear().col(0);
  s.rov_heading_deg = std::atan2(x_body.y(), x_body.x()) * 180.0 / M_PI;
  s.clients = clients;
  s.tracking_state = proto::ToString(state.tracking_state);
  s.stats = std::move(stats);
  if (std::isfinite(state.altitude_m)) {
    s.altitude_m = state.altitude_m;
    s.altitude_source = proto::ToString(state.altitude_source);
  }
  if (state.slam) {
    const SlamStatus& slam = *state.slam;
    s.slam = proto::SceneSummary::Slam{slam.state,      slam.map_id,         slam.keyframes,
                                       slam.map_points, slam.tracked_points, slam.track_ms};
  }
  if (state.playback) {
    const PlaybackStatus& pb = *state.playback;
    s.playback = proto::SceneSummary::Playback{pb.playing, pb.speed, pb.t_s, pb.duration_s};
  }
  if (state.ground) s.ground = SummarizeGround(*state.ground);
  s.scale = state.scale;
  s.world_up_source = state.world_up_source;
  s.estimate_error = state.estimate_error;
  if (state.past_maps) s.past_maps = static_cast<int>(state.past_maps->maps.size());
  return s;
}

}  // namespace egoexo::server
