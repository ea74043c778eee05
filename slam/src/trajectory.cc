#include "egoexo/slam/trajectory.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace egoexo::slam {

std::vector<StampedPose> ReadTumTrajectory(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open trajectory '" + path + "'");
  std::vector<StampedPose> poses;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream fields(line);
    double v[8];
    for (double& x : v) {
      if (!(fields >> x) || !std::isfinite(x)) {
        throw InputError(path + ":" + std::to_string(line_number) +
                         ": expected 8 numbers 'timestamp tx ty tz qx qy qz qw'");
      }
    }
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      throw InputError(path + ":" + std::to_string(line_number) +
                       ": quaternion is not unit length (norm " + std::to_string(q.norm()) + ")");
    }
    if (!poses.empty() && v[0] <= poses.back().t_s) {
      throw InputError(path + ":" + std::to_string(line_number) + ": timestamps must increase");
    }
    StampedPose p;
    p.t_s = v[0];
    p.T_world_cam.linear() = q.normalized().toRotationMatrix();
    p.T_world_cam.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    poses.push_back(p);
  }
  // Nanoseconds: ORB-SLAM3's SaveTrajectoryEuRoC (CameraTrajectory.txt of its EuRoC examples)
  // writes 1e9 t. A first time of 1e14 or more cannot be seconds (3 million years) but is 28
  // hours of nanoseconds; Unix times in nanoseconds are about 1.7e18.
  constexpr double kNanosecondsFrom = 1e14;
  if (!poses.empty() && poses.front().t_s >= kNanosecondsFrom) {
    for (StampedPose& p : poses) p.t_s *= 1e-9;
  }
  return poses;
}

void WriteTumTrajectory(const std::string& path, const std::vector<StampedPose>& poses) {
  std::ofstream out(path);
  if (!out) throw InputError("cannot write trajectory '" + path + "'");
  out << "# timestamp tx ty tz qx qy qz qw (T_world_cam, metres or SLAM units)\n";
  char buf[256];
  for (const auto& p : poses) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(p.T_world_cam.linear()).normalized();
    const Eigen::Vector3d& t = p.T_world_cam.translation();
    std::snprintf(buf, sizeof(buf), "%.9f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", p.t_s, t.x(),
                  t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    out << buf;
  }
  if (!out) throw InputError("error while writing trajectory '" + path + "'");
}

}  // namespace egoexo::slam
