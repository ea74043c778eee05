// What every scene source shares (the demo, a file or live input, a replay): the camera mount on
// the vehicle, the camera frames' JPEG quality, the EOB buffer and the ground. Apart from the
// simulator's own options (demo_dive.h), so that real-dive and replay code need no simulator.
#pragma once

#include <Eigen/Core>

#include "egoexo/common/transform.h"
#include "egoexo/ground/ground_options.h"
#include "frame_history.h"

namespace egoexo::server {

// The camera in the ROV's body frame (FLU, metres; config file rov.camera_position_m and
// rov.camera_tilt_down_deg). The defaults are the procedural BlueROV2-like model's nose.
struct CameraMount {
  Eigen::Vector3d position_body_m{0.225, 0.0, 0.02};
  double tilt_down_deg = 20.0;  // pitched down in its mount
  Isometry3 T_body_cam() const;
  void Check() const;  // throws InputError
};

struct SourceOptions {
  CameraMount mount;
  int camera_quality = 85;               // JPEG quality of the camera frames
  FrameHistoryOptions buffer;            // the EOB buffer of past camera frames
  bool ground = true;                    // fuse the ground (EgoExo++) from the keyframes
  ground::GroundOptions ground_options;  // the paper's parameters, in world units
  void Check() const;                    // throws InputError
};

}  // namespace egoexo::server
