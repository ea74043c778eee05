#include "trailing_choice.h"

#include <limits>

#include "egoexo/common/error.h"

namespace egoexo::server {

void AutoTrailingOptions::Check() const {
  if (!(margin_fraction >= 0 && margin_fraction < 0.5))
    throw InputError("auto trailing: margin_fraction must be in [0, 0.5)");
  if (!(min_height_fraction > 0 && min_height_fraction < max_height_fraction &&
        max_height_fraction <= 1))
    throw InputError("auto trailing: need 0 < min_height_fraction < max_height_fraction <= 1");
}

bool ProjectBox(const Eigen::AlignedBox3d& box_body, const Isometry3& T_world_body,
                const Isometry3& T_world_cam, const PinholeIntrinsics& K, Eigen::Vector2d* min_uv,
                Eigen::Vector2d* max_uv) {
  const Isometry3 T_cam_body = T_world_cam.inverse() * T_world_body;
  *min_uv = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  *max_uv = -*min_uv;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d p_cam =
        T_cam_body * box_body.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner));
    if (!(p_cam.z() > 1e-3)) return false;  // behind (or at) the camera
    const Eigen::Vector2d uv = K.Project(p_cam);
    *min_uv = min_uv->cwiseMin(uv);
    *max_uv = max_uv->cwiseMax(uv);
  }
  return min_uv->allFinite() && max_uv->allFinite();
}

const CameraFrame* AutoTrailingFrame(const FrameHistory& history, const Isometry3& T_world_body,
                                     const Eigen::AlignedBox3d& box_body,
                                     const PinholeIntrinsics& K,
                                     const AutoTrailingOptions& options) {
  if (box_body.isEmpty() || K.width <= 0 || K.height <= 0) return nullptr;
  const Eigen::Vector2d size(K.width, K.height);
  const Eigen::Vector2d lo = options.margin_fraction * size, hi = size - lo;
  const auto& frames = history.frames();
  for (auto it = frames.rbegin(); it != frames.rend(); ++it) {  // newest first
    Eigen::Vector2d min_uv, max_uv;
    if (!ProjectBox(box_body, T_world_body, (*it)->T_world_cam, K, &min_uv, &max_uv)) continue;
    if ((min_uv.array() < lo.array()).any() || (max_uv.array() > hi.array()).any()) continue;
    const double height_fraction = (max_uv.y() - min_uv.y()) / K.height;
    if (height_fraction < options.min_height_fraction ||
        height_fraction > options.max_height_fraction)
      continue;
    return it->get();
  }
  return nullptr;
}

bool CameraInsideVehicle(const Eigen::AlignedBox3d& box_body, const Isometry3& T_world_body,
                         const Isometry3& T_world_cam, const PinholeIntrinsics& K) {
  if (box_body.isEmpty()) return false;
  Eigen::Vector2d min_uv, max_uv;
  return !ProjectBox(box_body, T_world_body, T_world_cam, K, &min_uv, &max_uv);
}

}  // namespace egoexo::server
