// The live scene as the render and network threads see it: an immutable snapshot, replaced as a
// whole by the scene source (docs/ARCHITECTURE.md "Data flow": scene snapshot, versioned,
// immutable).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "bookmarks.h"
#include "egoexo/common/transform.h"
#include "egoexo/ground/ground_fusion.h"
#include "egoexo/pipeline/camera_frame.h"
#include "egoexo/pipeline/ingest_steps.h"
#include "egoexo/proto/messages.h"
#include "egoexo/proto/scene_states.h"
#include "frame_history.h"

namespace egoexo::server {

using pipeline::SlamStatus;  // null in a scene unless SLAM runs

// The SLAM map in the scene frame (the recorder keeps it): keyframe poses and map points.
struct SceneMap {
  uint32_t map_id = 0;
  std::vector<std::pair<double, Isometry3>> keyframes;  // (t_s, T_world_cam)
  struct Point {
    Eigen::Vector3d p_world;
    Eigen::Vector3f colour_rgb;  // 0..1
    int observations = 0;
  };
  std::vector<Point> points;
};

// The dive clock of a replayed recording (--replay): what every client sees.
struct PlaybackStatus {
  bool playing = false;
  double speed = 1;
  double t_s = 0;          // dive time, seconds from the recording's first frame
  double duration_s = 0;   // of the recording
  std::string by, action;  // who last played, paused, sought, jumped or set the speed, and what
  // The recording's bookmarks (issue 23), replaced as a whole when they change; `version` tells
  // the network thread which clients have the newest.
  struct Bookmarks {
    uint64_t version = 0;
    std::vector<Bookmark> list;
  };
  std::shared_ptr<const Bookmarks> bookmarks;
};

// Earlier SLAM maps placed in the current world (docs/TELEMETRY.md "Nothing the pilot saw is
// wiped"): their ground tiles, dimmed, and their paths, so that what the pilot saw does not vanish
// when SLAM starts a new map. Immutable once published.
struct PastMaps {
  uint64_t version = 0;  // changes when a map is added or the maps move
  struct Map {
    uint32_t map_id = 0;
    Isometry3 T_world_ground = Isometry3::Identity();
    std::vector<std::shared_ptr<const Mesh>> tiles;  // dimmed copies of the map's last tiles
    std::vector<std::array<double, 3>> path;         // world, metres
  };
  std::vector<Map> maps;
};

struct SceneState {
  uint64_t version = 0;  // increases by one per published state
  // The version at which what the views draw last changed (0: at this one). A paused replay
  // republishes its state for the scene messages, and nothing needs drawing again.
  uint64_t drawn_version = 0;
  uint64_t DrawnVersion() const { return drawn_version ? drawn_version : version; }
  uint64_t capture_time_ns = 0;  // wall clock (Unix ns) at which this state was true
  double dive_time_s = 0;        // time since the start of the dive
  Isometry3 T_world_body = Isometry3::Identity();  // the ROV (FLU body frame) in the world
  std::shared_ptr<const CameraFrame> camera;       // newest camera frame (null before the first)
  std::shared_ptr<const FrameHistory> history;     // the EOB buffer (null before the first)
  // The ROV's path so far (world, metres), a point per 0.1 m travelled; shared, append-only.
  std::shared_ptr<const std::vector<std::array<double, 3>>> trajectory;
  // Changes when the path is replaced rather than extended (a new SLAM map, the world re-fixed):
  // clients then get it whole again.
  uint64_t trajectory_epoch = 0;
  double altitude_m = NAN;  // camera centre above the ground (NaN: unknown)
  double depth_m = NAN;     // below the surface, from the vehicle's telemetry (NaN: unknown)
  // World x east and y north (the heading from the compass, docs/TELEMETRY.md); else the world's
  // x is the first camera's (a map frame) and a heading is relative to it.
  bool heading_north = false;
  proto::AltitudeSource altitude_source = proto::AltitudeSource::kUnknown;
  // How the pose was obtained (SLAM's state, an external pose, the truth) or why there is none.
  proto::SceneTracking tracking_state = proto::SceneTracking::kInitializing;
  std::shared_ptr<const SlamStatus> slam;  // null unless SLAM runs
  // The fused ground (tiles for the orbit view, the latest keyframe's metrics); null before the
  // first ground keyframe.
  std::shared_ptr<const ground::GroundSnapshot> ground;
  std::optional<PlaybackStatus> playback;     // replays only
  std::shared_ptr<const PastMaps> past_maps;  // null: none
  // SLAM-posed sources: the scene world's scale and where up came from (docs/TELEMETRY.md).
  std::optional<proto::SceneSummary::Scale> scale;
  std::string world_up_source;
  // The demo on SLAM only: the estimate's live error against the truth.
  std::optional<proto::SceneSummary::EstimateError> estimate_error;
  // Our SLAM's map (file and live inputs), made only for an observer (the recorder).
  std::shared_ptr<const SceneMap> map;
};

// The path rule of every source: a point each time the ROV is this far from the last one.
constexpr double kPathStepM = 0.1;
inline bool PathMoved(const std::array<double, 3>& last, const Eigen::Vector3d& p) {
  return (Eigen::Vector3d(last[0], last[1], last[2]) - p).norm() >= kPathStepM;
}

// `path` with `p` appended when it moved (a copy: the old path may be in published scenes).
inline std::shared_ptr<const std::vector<std::array<double, 3>>> ExtendPath(
    std::shared_ptr<const std::vector<std::array<double, 3>>> path, const Eigen::Vector3d& p) {
  if (path && !PathMoved(path->back(), p)) return path;
  auto grown = path ? std::make_shared<std::vector<std::array<double, 3>>>(*path)
                    : std::make_shared<std::vector<std::array<double, 3>>>();
  grown->push_back({p.x(), p.y(), p.z()});
  return grown;
}

}  // namespace egoexo::server
