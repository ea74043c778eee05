// One encoded image as it travels to clients: shared (immutable) by every session that shows it.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "egoexo/proto/frame_header.h"

namespace egoexo::pipeline {

struct EncodedFrame {
  std::vector<uint8_t> jpeg;
  int width = 0, height = 0, quality = 0;
  float render_ms = 0, encode_ms = 0;
  uint64_t scene_version = 0, capture_time_ns = 0;
  proto::ViewMode mode = proto::ViewMode::kOrbit;
  uint16_t flags = 0;  // the frame header's (proto::kFrameFlag*), but for the camera bit
  // The camera that drew it (orbit frames; the frame header's camera, protocol version 2).
  std::optional<proto::FrameHeader::Camera> camera;
};

}  // namespace egoexo::pipeline
