// Vehicle models from mesh files through assimp (hidden): glTF/GLB (Draco-compressed too), DAE,
// OBJ, STL, PLY. Pure I/O; any thread may call it.
#pragma once

#include <Eigen/Core>
#include <string>

#include "egoexo/common/mesh.h"

namespace egoexo {

struct MeshFileOptions {
  double scale = 1.0;  // file units to metres
  // File axes to the body frame (FLU: x forward, y left, z up): rotations about x, then y, then z
  // (degrees). glTF files are y up: rotate_deg = (90, 0, 0) brings y up to z up.
  Eigen::Vector3d rotate_deg = Eigen::Vector3d::Zero();
  bool center = true;                              // move the bounding box's centre to the origin
  Eigen::Vector3f default_rgb{0.6f, 0.6f, 0.62f};  // for materials without a diffuse colour
  void Check() const;                              // throws InputError
};

// Throws InputError naming the file and what is wrong with it (missing, unreadable, no
// triangles). Materials keep their diffuse (or glTF base) colour; textures are not loaded.
Mesh LoadMeshFile(const std::string& path, const MeshFileOptions& options);

}  // namespace egoexo
