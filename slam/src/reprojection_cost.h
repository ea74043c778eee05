// The reprojection residual of bundle adjustment (Ceres, automatic derivatives): a point p_world
// seen by a camera with pose T_cam_world = [angle-axis | t] (6 parameters) at undistorted pixel
// uv, whitened by the keypoint's 1 / sigma. Shared by local BA and the two-view refinement.
#pragma once

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Core>

#include "egoexo/common/camera.h"

namespace egoexo::slam::internal {

struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& uv, const PinholeIntrinsics& K, double inv_sigma)
      : u(uv.x()), v(uv.y()), fx(K.fx), fy(K.fy), cx(K.cx), cy(K.cy), w(inv_sigma) {}
  template <typename T>
  bool operator()(const T* pose, const T* point, T* residual) const {
    T p[3];
    ceres::AngleAxisRotatePoint(pose, point, p);
    p[0] += pose[3];
    p[1] += pose[4];
    p[2] += pose[5];
    if (p[2] <= T(1e-9)) return false;  // behind the camera: Ceres rejects the step
    residual[0] = (T(fx) * p[0] / p[2] + T(cx) - T(u)) * T(w);
    residual[1] = (T(fy) * p[1] / p[2] + T(cy) - T(v)) * T(w);
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector2d& uv, const PinholeIntrinsics& K,
                                     double inv_sigma) {
    return new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6, 3>(
        new ReprojectionCost(uv, K, inv_sigma));
  }
  double u, v, fx, fy, cx, cy, w;
};

}  // namespace egoexo::slam::internal
