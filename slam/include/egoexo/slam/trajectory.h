// Camera trajectories in the TUM RGB-D format, one pose per line:
//   timestamp tx ty tz qx qy qz qw
// the pose of the camera in the world (p_world = T_world_cam p_cam), timestamp in seconds.
// Lines starting with '#' and blank lines are skipped. Pure I/O; any thread may call these.
#pragma once

#include <string>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/common/transform.h"

namespace egoexo::slam {

struct StampedPose {
  double t_s = 0;
  Isometry3 T_world_cam = Isometry3::Identity();
};

// Throws InputError naming the file, the line and the problem. Times in nanoseconds (a first
// timestamp of 1e14 or more, as ORB-SLAM3's EuRoC-format CameraTrajectory.txt) are converted to
// seconds.
std::vector<StampedPose> ReadTumTrajectory(const std::string& path);
// Writes with 9 decimals (nanosecond timestamps); throws InputError if the file cannot be written.
void WriteTumTrajectory(const std::string& path, const std::vector<StampedPose>& poses);

}  // namespace egoexo::slam
