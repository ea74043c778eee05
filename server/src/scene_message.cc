#include "scene_message.h"

#include <algorithm>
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
                                   std::vector<std::pair<std::string, double>> stats,
                                   double clearance_m) {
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
  // The instruments: a compass heading (clockwise from world y) and the body's pitch and roll
  // (FLU body: pitch = asin(x_body.z), roll = atan2(y_body.z, z_body.z), right side down +).
  const Eigen::Matrix3d R_world_body = state.T_world_body.linear();
  s.rov_compass_deg = std::fmod(450.0 - s.rov_heading_deg, 360.0);
  s.heading_reference = state.heading_north ? "north" : "map";
  s.rov_pitch_deg = std::asin(std::clamp(x_body.z(), -1.0, 1.0)) * 180.0 / M_PI;
  s.rov_roll_deg = std::atan2(R_world_body(2, 1), R_world_body(2, 2)) * 180.0 / M_PI;
  if (std::isfinite(state.depth_m)) s.depth_m = state.depth_m;
  s.dive_s = state.playback ? state.playback->t_s : state.dive_time_s;
  // The clearance alarm only in metres: an altitude in SLAM units (no scale) says nothing.
  const bool metric = !state.scale || state.scale->source != "none";
  s.alarm.clearance_m = clearance_m;
  s.alarm.clearance = metric && std::isfinite(state.altitude_m) && state.altitude_m < clearance_m;
  if (state.camera) s.alarm.camera = pipeline::ToString(state.camera->exposure);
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
    s.playback = proto::SceneSummary::Playback{
        pb.playing, pb.speed, pb.t_s, pb.duration_s, pb.bookmarks ? pb.bookmarks->version : 0,
        pb.by,      pb.action};
  }
  if (state.ground) s.ground = SummarizeGround(*state.ground);
  s.scale = state.scale;
  s.world_up_source = state.world_up_source;
  s.estimate_error = state.estimate_error;
  if (state.past_maps) s.past_maps = static_cast<int>(state.past_maps->maps.size());
  return s;
}

}  // namespace egoexo::server
