// The ground pipeline of one dive, keyframe by keyframe (the paper's "Ground surface
// estimation" stages i-iv): candidates on the ground side of the horizon -> RANSAC plane with
// the normal prior -> ground labels -> textured patch -> fusion into tiles; the paper's
// per-frame metrics (Eqs. 7-10); and immutable snapshots of the fused tiles for the renderer.
//
// Threading: Process() from one thread (the ground thread); Snapshot() results are immutable
// and may be read by any thread.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "egoexo/ground/ground_map.h"
#include "egoexo/ground/ground_options.h"
#include "egoexo/ground/patch.h"
#include "egoexo/ground/plane.h"

namespace egoexo::ground {

// A map point as the ground pipeline sees it (from SLAM, or a true-point source).
struct GroundPoint {
  uint64_t id = 0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  int observations = 0;  // keyframes that see it
};

// One keyframe: its image (8-bit BGR), pose and the map points it sees.
struct GroundInput {
  uint64_t frame_index = 0;
  // The SLAM map the pose and points belong to: a new map is a new world frame, so the ground
  // starts again (its tiles are dropped, its metrics history kept).
  uint32_t map_id = 0;
  double t_s = 0;
  cv::Mat image_bgr;
  Isometry3 T_world_cam = Isometry3::Identity();
  std::vector<GroundPoint> points;
};

// The paper's per-frame metrics (Eqs. 7-10). NaN where undefined (no plane; the first plane has
// no drift).
struct FrameMetrics {
  uint64_t frame_index = 0;
  double t_s = 0;
  int points = 0;      // map points seen by the keyframe
  int candidates = 0;  // after the horizon prior and the depth/observation checks
  bool success = false;
  int inliers = 0;
  double inlier_fraction = NAN;   // Eq. 7
  double rmse_u = NAN;            // Eq. 8
  double normal_drift_deg = NAN;  // Eq. 9, against the previous successful frame
  double altitude_u = NAN;        // Eq. 10: n·c + d
  double altitude_drift_u = NAN;  // |h_i - h_{i-1}| against the previous successful frame
  uint32_t map_id = 0;
  bool new_map = false;   // the ground was restarted for a new SLAM map at this keyframe
  int ground_points = 0;  // labelled ground (within the band, below the camera)
  int patch_triangles = 0;
  int cells_updated = 0;
  int tiles_changed = 0;
  double ms = 0;                     // wall time of Process()
  Plane plane;                       // valid when success
  std::vector<uint64_t> ground_ids;  // ids of the labelled ground points
};

// Means over frames, like the paper's Tables 1 and 3.
struct MetricsSummary {
  int frames = 0;
  double success_rate = NAN;
  double inlier_fraction = NAN;
  double rmse_u = NAN;
  double normal_drift_deg = NAN;
  double altitude_drift_u = NAN;
  double altitude_std_u = NAN;  // spread of the altitude over the successful frames
  double median_ms = NAN;
};
MetricsSummary Summarize(const std::vector<FrameMetrics>& frames);
// CSV with a header row, one line per frame (the tool's output).
std::string MetricsCsvHeader();
std::string MetricsCsvRow(const FrameMetrics& m);

// The fused tiles as the renderer takes them: each tile's mesh in the ground frame and a revision
// that changes whenever the tile is rebuilt. Immutable.
struct GroundTileMesh {
  uint64_t revision = 0;
  std::shared_ptr<const Mesh> mesh;  // ground frame
};
struct GroundSnapshot {
  uint64_t version = 0;  // increases with every Process()
  Isometry3 T_world_ground = Isometry3::Identity();
  std::map<int64_t, GroundTileMesh> tiles;  // by TileKey::Packed()
  FrameMetrics last;                        // the latest keyframe's metrics
  MetricsSummary summary;                   // over every keyframe so far
  size_t memory_bytes = 0;                  // of the fused map
  size_t triangles = 0;                     // over every tile mesh
  // The sparse map points of the latest keyframes (at most `kMaxShownPoints`), each a small
  // octahedron, ground points tinted: what the orbit view draws on request. World frame.
  std::shared_ptr<const Mesh> points_mesh;
  size_t points = 0;
};

class GroundFusion {
 public:
  // `project`: the calibration's projection (lens model included); `image`: its size.
  GroundFusion(const GroundOptions& options, ProjectFn project, ImageSize image);

  FrameMetrics Process(const GroundInput& input);
  // The latest snapshot (rebuilt tiles replace old ones; unchanged tiles are shared).
  std::shared_ptr<const GroundSnapshot> Snapshot() const { return snapshot_; }
  const GroundMap& map() const { return map_; }
  const std::vector<FrameMetrics>& history() const { return history_; }
  // World up: the ground frame's z once a plane exists, else the first keyframe's camera -y.
  const Eigen::Vector3d& up_world() const { return up_world_; }
  // Camera altitude above the fused ground at its (x, y), else above the latest plane.
  double AltitudeAt(const Eigen::Vector3d& camera_world) const;

 private:
  GroundOptions options_;
  ProjectFn project_;
  ImageSize image_;
  GroundMap map_;
  bool have_up_ = false;
  Eigen::Vector3d up_world_ = Eigen::Vector3d::UnitZ();
  std::vector<FrameMetrics> history_;
  int last_success_index_ = -1;  // into history_ (of the current map)
  bool have_map_id_ = false;
  uint32_t map_id_ = 0;
  std::shared_ptr<const GroundSnapshot> snapshot_;
  uint64_t revision_ = 0;
  // Recent keyframes' points (world) and whether each was labelled ground, oldest first.
  std::vector<std::vector<std::pair<Eigen::Vector3f, bool>>> recent_points_;
};

}  // namespace egoexo::ground
