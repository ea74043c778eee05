// The scene's world for a SLAM-posed dive (docs/TELEMETRY.md "One metric world"): per SLAM map, a
// MetricWorldEstimator fed at each keyframe with the telemetry at its time. While the estimate
// settles, the views follow it and the map's ground keyframes are held (in SLAM units); once it
// has converged (or after `max_hold_keyframes`), the map's world is fixed, the held keyframes are
// released into it, and it no longer moves, so the fused ground stays consistent.
//
// Threading: one thread (the ingest thread).
#pragma once

#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "egoexo/ground/ground_fusion.h"
#include "egoexo/pipeline/metric_world.h"
#include "egoexo/pipeline/pose_source.h"
#include "egoexo/pipeline/telemetry_source.h"

namespace egoexo::pipeline {

struct SceneWorldOptions {
  MetricWorldOptions metric;
  double manual_scale = 0;  // --map-scale (metres per SLAM unit); 0: from the sensors
  // Keyframes of a map after which its world is fixed even without a converged scale (the ground
  // is then fused in SLAM units, or at the manual scale).
  int max_hold_keyframes = 40;
  // With the scale from the sensors, keyframes used to find up before the world is fixed.
  int min_up_keyframes = 5;
  // Telemetry older than this at a keyframe is stale: the scale holds, flagged.
  double stale_after_s = 2.0;
  void Check() const;  // throws InputError
};

struct SceneWorldStep {
  bool world_changed = false;  // the SLAM -> scene map moved: re-express what was kept
  bool fixed_now = false;      // the map's world was fixed at this step
  MetricWorld previous;        // the map before (valid when world_changed)
  bool new_map = false;
  // Ground keyframes to fuse now, in the scene world (held ones first, when the world was fixed
  // at this step).
  std::vector<ground::GroundInput> ground;
};

// Where an earlier SLAM map's world lies in a new one's (docs/TELEMETRY.md "Nothing the pilot saw
// is wiped"): both worlds level, compass-aligned and metric, the translation that puts the ROV's
// last position in the old world where the new map first saw it, raised by the depth change
// (the horizontal motion during the loss is unknown and taken as none). Nothing when either world
// lacks the compass or metres. p_new = p_old + t.
std::optional<Eigen::Vector3d> PlaceEarlierMap(const MetricWorld& old_world,
                                               const Eigen::Vector3d& p_old_last_world,
                                               double depth_old_m, const MetricWorld& new_world,
                                               const Eigen::Vector3d& p_new_first_world,
                                               double depth_new_m);

class SceneWorld {
 public:
  // `telemetry` may be null (no sensors: up from the body, scale manual or SLAM units).
  SceneWorld(const SceneWorldOptions& options, const Isometry3& T_body_cam,
             TelemetrySource* telemetry);
  // Each posed frame, in order.
  SceneWorldStep Observe(const Frame& frame, const PoseResult& pose);
  const MetricWorld& world() const { return world_; }
  bool fixed() const { return fixed_; }
  bool stale() const { return stale_; }
  uint32_t map_id() const { return map_id_; }
  // Ground lengths (thresholds, cells) are the paper's SLAM-unit values: in the scene they are
  // worth this many scene units (the manual scale; 1 when the scene is in metres or SLAM units).
  double ground_length_factor() const;

 private:
  void Fix(SceneWorldStep* step);
  ground::GroundInput ToWorld(ground::GroundInput input) const;

  SceneWorldOptions options_;
  Isometry3 T_body_cam_;
  TelemetrySource* telemetry_;
  uint32_t map_id_ = 0;
  std::unique_ptr<MetricWorldEstimator> estimator_;
  MetricWorld world_;
  bool fixed_ = false;
  bool stale_ = false;
  std::deque<ground::GroundInput> held_;  // SLAM units, until the world is fixed
};

}  // namespace egoexo::pipeline
