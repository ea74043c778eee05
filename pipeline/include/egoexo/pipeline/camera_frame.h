// One frame of the ROV's camera as the pipeline keeps it: its pose and its JPEG (kept as
// compressed bytes: the EOB buffer of 100 frames then costs a few MB, not 100 x 900 KB).
#pragma once

#include <cstdint>
#include <memory>

#include "egoexo/common/transform.h"
#include "egoexo/pipeline/encoded_frame.h"
#include "egoexo/pipeline/exposure.h"

namespace egoexo::pipeline {

struct CameraFrame {
  uint64_t number = 0;     // from 1
  double t_s = 0;          // dive time of the exposure
  bool pose_valid = true;  // false while tracking is lost (never buffered then)
  Isometry3 T_world_cam = Isometry3::Identity();
  std::shared_ptr<const EncodedFrame> jpeg;
  Exposure exposure = Exposure::kUnknown;  // of the image (exposure.h); unknown for a replay
};

}  // namespace egoexo::pipeline
