// Camera poses and map points from an external SLAM system (e.g. ORB-SLAM3's
// CameraTrajectory.txt in TUM format, and a PLY export of its map), for running the server's
// ground reconstruction and rendering on someone else's tracking. Immutable once loaded; any
// thread may read it.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "egoexo/common/transform.h"
#include "egoexo/slam/trajectory.h"

namespace egoexo::slam {

class ExternalPoses {
 public:
  // `tum_path`: TUM trajectory, T_world_cam per timestamp (ReadTumTrajectory; at least one
  // pose). `ply_path` (optional): map points in the same world frame, a PLY whose "vertex"
  // element has x y z as float or double, ASCII or binary_little_endian (other properties and
  // elements are ignored). Throws InputError naming the file and the problem.
  static ExternalPoses Load(const std::string& tum_path, const std::string& ply_path = "");

  // T_world_cam of the pose nearest to `t_s` (seconds), if one lies within `max_dt_s`.
  std::optional<Isometry3> PoseAt(double t_s, double max_dt_s) const;

  const std::vector<StampedPose>& poses() const { return poses_; }
  const std::vector<Eigen::Vector3d>& points_world() const { return points_world_; }

 private:
  std::vector<StampedPose> poses_;  // increasing t_s
  std::vector<Eigen::Vector3d> points_world_;
};

// Reads the x y z of a PLY's "vertex" element (see ExternalPoses::Load). Throws InputError.
std::vector<Eigen::Vector3d> ReadPlyPoints(const std::string& path);

}  // namespace egoexo::slam
