#include "ray_table.h"

#include <algorithm>

namespace egoexo::render_internal {

namespace {

bool Same(const RayTable& t, const PinholeIntrinsics& k, const RadTanDistortion& d) {
  const PinholeIntrinsics& K = t.K;
  const RadTanDistortion& distortion = t.distortion;
  return t.rays.size() == static_cast<size_t>(k.width) * k.height && K.fx == k.fx && K.fy == k.fy &&
         K.cx == k.cx && K.cy == k.cy && K.width == k.width && K.height == k.height &&
         distortion.k1 == d.k1 && distortion.k2 == d.k2 && distortion.p1 == d.p1 &&
         distortion.p2 == d.p2 && distortion.k3 == d.k3;
}

}  // namespace

bool RayTable::Update(const PinholeIntrinsics& k, const RadTanDistortion& d) {
  if (Same(*this, k, d)) return false;
  K = k;
  distortion = d;
  const CameraModel model{k, d};
  const size_t n = static_cast<size_t>(k.width) * k.height;
  rays.resize(n);
  valid.assign(n, 0);
  min_xy = Eigen::Vector2f::Constant(1e30f);
  max_xy = Eigen::Vector2f::Constant(-1e30f);
  for (int y = 0; y < k.height; ++y) {
    for (int x = 0; x < k.width; ++x) {
      const size_t i = static_cast<size_t>(y) * k.width + x;
      const Eigen::Vector3d ray = model.Unproject({x, y});
      rays[i] = ray.cast<float>();
      // A twentieth of a pixel back: the inversion converged on this pixel.
      if (ray.z() > 0 && (model.Project(ray) - Eigen::Vector2d(x, y)).squaredNorm() < 0.0025) {
        valid[i] = 1;
        const Eigen::Vector2f xy = rays[i].head<2>() / rays[i].z();
        min_xy = min_xy.cwiseMin(xy);
        max_xy = max_xy.cwiseMax(xy);
      }
    }
  }
  if (min_xy.x() > max_xy.x()) min_xy = max_xy = Eigen::Vector2f::Zero();
  return true;
}

}  // namespace egoexo::render_internal
