// Helpers shared by the renderer's tests.
#pragma once

#include "egoexo/common/transform.h"

namespace egoexo {

// A pose that only translates by `t` (metres).
inline Isometry3 At(const Eigen::Vector3d& t) {
  Isometry3 T = Isometry3::Identity();
  T.translation() = t;
  return T;
}

}  // namespace egoexo
