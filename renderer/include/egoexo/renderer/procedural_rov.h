// A procedural BlueROV2-like vehicle, so that the demo needs no mesh files.
//
// Body frame (FLU, as ROS REP-103): x forward, y left, z up, origin at the centre of the frame,
// metres. Size about 0.46 x 0.34 x 0.25 m like a BlueROV2.
#pragma once

#include <memory>

#include "egoexo/common/transform.h"
#include "egoexo/common/mesh.h"

namespace egoexo {

struct RovModel {
  std::shared_ptr<const Mesh> mesh;  // body frame
  Isometry3 T_body_cam;              // the front camera (OpenCV frame) in the body frame
};

// Frame plates, main and battery tubes, buoyancy block, six thrusters (four vectored, two
// vertical), the front camera dome and two lamps.
RovModel MakeProceduralRov();

// The camera mount used by MakeProceduralRov: camera at the nose, looking along body x, image
// right = body -y, image down = body -z, tilted down by `tilt_down_deg`.
Isometry3 NoseCameraMount(const Eigen::Vector3d& p_body_cam, double tilt_down_deg);

}  // namespace egoexo
