// Shared set-up of the ground unit tests: a 640x480 pinhole camera 1.5 m above the z = 0 plane,
// pitched 40 degrees down, and ground points scattered over what it sees.
#pragma once

#include <random>
#include <vector>

#include "egoexo/common/camera.h"
#include "egoexo/common/transform.h"
#include "egoexo/ground/patch.h"

namespace egoexo::ground::testing {

inline PinholeIntrinsics TestIntrinsics() {
  return PinholeIntrinsics::FromHorizontalFov(80.0, 640, 480);
}
inline ProjectFn TestProject() {
  const PinholeIntrinsics K = TestIntrinsics();
  return [K](const Eigen::Vector3d& p_cam) { return K.Project(p_cam); };
}
inline ImageSize TestImage() { return {640, 480}; }

// Camera at (x, y, altitude) looking along +x, pitched down.
inline Isometry3 TestCamera(double x = 0, double y = 0, double altitude = 1.5,
                            double pitch_deg = 40.0) {
  const double p = pitch_deg * M_PI / 180.0;
  const Eigen::Vector3d eye(x, y, altitude);
  return LookAt(eye, eye + Eigen::Vector3d(std::cos(p), 0, -std::sin(p)), Eigen::Vector3d::UnitZ());
}

// Points on the surface z = height(x, y) that the camera sees (rays through random pixels).
template <typename Height>
std::vector<Eigen::Vector3d> VisibleSurfacePoints(const Isometry3& T_world_cam, int count,
                                                  Height height, uint32_t seed = 3) {
  const PinholeIntrinsics K = TestIntrinsics();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, K.width - 1), v(0, K.height - 1);
  std::vector<Eigen::Vector3d> out;
  while (static_cast<int>(out.size()) < count) {
    const Eigen::Vector3d ray = T_world_cam.linear() * K.Unproject({u(rng), v(rng)});
    if (ray.z() >= -0.05) continue;  // above or near the horizon: no ground there
    // March to the surface (heights vary slowly in these tests).
    Eigen::Vector3d p = T_world_cam.translation();
    double t = 0;
    for (int it = 0; it < 60; ++it) {
      const Eigen::Vector3d q = p + t * ray;
      t += (q.z() - height(q.x(), q.y())) / -ray.z() * 0.5;
    }
    const Eigen::Vector3d q = p + t * ray;
    if ((q - p).norm() > 8) continue;  // too far to matter
    out.push_back(q);
  }
  return out;
}

}  // namespace egoexo::ground::testing
