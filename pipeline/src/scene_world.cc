#include "egoexo/pipeline/scene_world.h"

#include <cmath>
#include <cstdio>

#include "egoexo/common/error.h"

namespace egoexo::pipeline {
namespace {

bool Moved(const MetricWorld& a, const MetricWorld& b) {
  return std::abs(a.scale.metres_per_unit / b.scale.metres_per_unit - 1) > 1e-9 ||
         !a.R_world_slam.isApprox(b.R_world_slam, 1e-12);
}

}  // namespace

void SceneWorldOptions::Check() const {
  metric.Check();
  if (!(manual_scale >= 0) || !std::isfinite(manual_scale))
    throw InputError("--map-scale must be > 0 (metres per SLAM unit)");
  if (max_hold_keyframes < 1 || min_up_keyframes < 1)
    throw InputError("max_hold_keyframes and min_up_keyframes must be >= 1");
  if (!(stale_after_s > 0)) throw InputError("stale_after_s must be > 0");
}

SceneWorld::SceneWorld(const SceneWorldOptions& options, const Isometry3& T_body_cam,
                       TelemetrySource* telemetry)
    : options_((options.Check(), options)), T_body_cam_(T_body_cam), telemetry_(telemetry) {
  estimator_ =
      std::make_unique<MetricWorldEstimator>(options_.metric, T_body_cam_, options_.manual_scale);
  world_ = estimator_->Estimate();
}

double SceneWorld::ground_length_factor() const {
  return options_.manual_scale > 0 ? options_.manual_scale : 1.0;
}

ground::GroundInput SceneWorld::ToWorld(ground::GroundInput input) const {
  input.T_world_cam = world_.ToWorld(input.T_world_cam);
  for (auto& p : input.points) p.p_world = world_.ToWorld(p.p_world);
  return input;
}

std::optional<Eigen::Vector3d> PlaceEarlierMap(const MetricWorld& old_world,
                                               const Eigen::Vector3d& p_old_last_world,
                                               double depth_old_m, const MetricWorld& new_world,
                                               const Eigen::Vector3d& p_new_first_world,
                                               double depth_new_m) {
  const auto metric = [](const MetricWorld& w) {
    return w.heading_from_compass && w.up_source == UpSource::kAttitude &&
           (w.scale.source == ScaleSource::kAltimeter || w.scale.source == ScaleSource::kDepth ||
            w.scale.source == ScaleSource::kCameraHeight);
  };
  if (!metric(old_world) || !metric(new_world) || !std::isfinite(depth_old_m) ||
      !std::isfinite(depth_new_m))
    return std::nullopt;
  // Deeper now (depth_new > depth_old): the old position is higher than the new first one.
  return p_new_first_world + Eigen::Vector3d(0, 0, depth_new_m - depth_old_m) - p_old_last_world;
}

void SceneWorld::Fix(SceneWorldStep* step) {
  fixed_ = true;
  step->fixed_now = true;
  const auto& s = world_.scale;
  std::fprintf(stderr,
               "egoexo: map %u: world fixed after %d keyframes: up from %s, scale %.4g "
               "m per SLAM unit from %s (confidence %.2f, %d samples)%s%s\n",
               map_id_, estimator_->keyframes(), ToString(world_.up_source), s.metres_per_unit,
               ToString(s.source), s.confidence, s.samples, s.note.empty() ? "" : "; ",
               s.note.c_str());
  while (!held_.empty()) {
    step->ground.push_back(ToWorld(std::move(held_.front())));
    held_.pop_front();
  }
}

SceneWorldStep SceneWorld::Observe(const Frame& frame, const PoseResult& pose) {
  SceneWorldStep step;
  if (pose.map_id != map_id_ && pose.T_world_cam) {
    // A new SLAM map is a new SLAM world: estimate its scale and up afresh.
    map_id_ = pose.map_id;
    step.new_map = true;
    estimator_ =
        std::make_unique<MetricWorldEstimator>(options_.metric, T_body_cam_, options_.manual_scale);
    held_.clear();
    fixed_ = false;
    world_ = estimator_->Estimate();
  }
  if (pose.keyframe && pose.T_world_cam) {
    const TelemetrySample t = telemetry_ ? telemetry_->At(frame.t_s) : TelemetrySample{};
    stale_ = telemetry_ && t.age_s > options_.stale_after_s;
    if (!fixed_) {
      MetricKeyframe k;
      k.t_s = frame.t_s;
      k.T_slam_cam = *pose.T_world_cam;
      if (pose.ground) {
        for (const auto& p : pose.ground->points) k.points_slam.push_back(p.p_world);
      }
      k.q_world_body = t.q_world_body;
      k.depth_m = t.depth_m;
      k.range_m = t.range_m;
      estimator_->Add(std::move(k));
      const MetricWorld next = estimator_->Estimate();
      if (Moved(next, world_)) {
        step.world_changed = true;
        step.previous = world_;
      }
      world_ = next;
    }
  }
  if (pose.ground) {
    if (fixed_) {
      step.ground.push_back(ToWorld(*pose.ground));
    } else {
      held_.push_back(*pose.ground);
    }
  }
  if (!fixed_ && pose.keyframe) {
    const bool sensors = telemetry_ != nullptr && options_.manual_scale == 0;
    const bool ready = world_.scale.converged &&
                       (!sensors || estimator_->keyframes() >= options_.min_up_keyframes);
    const bool no_telemetry_needed =
        !sensors && estimator_->keyframes() >= options_.min_up_keyframes;
    if (ready || no_telemetry_needed || estimator_->keyframes() >= options_.max_hold_keyframes)
      Fix(&step);
  }
  return step;
}

}  // namespace egoexo::pipeline
