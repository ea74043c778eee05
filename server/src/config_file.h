// The server's JSON configuration file (--config FILE): settings that do not fit on a command
// line. Every key is checked; unknown keys are reported, not ignored.
//
//   {
//     "rov": {
//       "model": "bluerov2.glb",           // mesh file (glTF/GLB, DAE, OBJ, STL, PLY); default:
//                                          // the procedural BlueROV2-like vehicle
//       "scale": 1.0,                      // file units to metres
//       "rotate_deg": [0, 0, 0],           // file axes to the FLU body frame (x, y, z order)
//       "points": 0,                       // > 0: the trailing view draws that many sampled
//                                          // points (the paper: 10000) instead of the solid
//       "camera_position_m": [0.225, 0, 0.02],  // camera centre in the body frame
//       "camera_tilt_down_deg": 20         // camera pitched down in its mount
//     },
//     "buffer": {"frames": 100, "min_translation": 0.001, "min_rotation_deg": 0.1},
//     "ground": {"every_s": 0.5,                // a ground keyframe this often (dive time)
//                "plane.inlier_threshold_u": 0.1}  // any ground::SetOption name (metres here)
//   }
#pragma once

#include <string>

#include "options.h"

namespace egoexo::server {

// Applies the file's settings to `options`; throws InputError naming the file and the key.
void ApplyConfigFile(const std::string& path, ServerOptions* options);

}  // namespace egoexo::server
