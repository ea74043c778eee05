#include "egoexo/proto/frame_header.h"

#include <algorithm>
#include <bit>
#include <cstring>

namespace egoexo::proto {
namespace {

// Explicit little-endian stores/loads: correct on any host byte order.
template <typename T>
void Store(uint8_t* out, size_t offset, T value) {
  uint8_t bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  std::memcpy(out + offset, bytes, sizeof(T));
}

template <typename T>
T Load(const uint8_t* in, size_t offset) {
  uint8_t bytes[sizeof(T)];
  std::memcpy(bytes, in + offset, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

}  // namespace

void SerializeFrameHeader(const FrameHeader& h, uint8_t* out) {
  using namespace offsets;
  Store<uint32_t>(out, kMagic, kFrameMagic);
  Store<uint16_t>(out, kVersion, kFrameVersion);
  Store<uint16_t>(out, kHeaderBytes, static_cast<uint16_t>(kFrameHeaderBytes));
  Store<uint32_t>(out, kSeq, h.seq);
  Store<uint8_t>(out, kMode, static_cast<uint8_t>(h.mode));
  Store<uint8_t>(out, kQuality, h.quality);
  Store<uint16_t>(out, kFlags, h.flags);
  Store<uint64_t>(out, kFrameNumber, h.frame_number);
  Store<uint64_t>(out, kSceneVersion, h.scene_version);
  Store<uint64_t>(out, kCaptureTimeNs, h.capture_time_ns);
  Store<uint64_t>(out, kViewReceivedNs, h.view_received_ns);
  Store<uint64_t>(out, kSentNs, h.sent_ns);
  Store<float>(out, kRenderMs, h.render_ms);
  Store<float>(out, kEncodeMs, h.encode_ms);
  Store<uint16_t>(out, kWidth, h.width);
  Store<uint16_t>(out, kHeight, h.height);
  Store<uint32_t>(out, kJpegBytes, h.jpeg_bytes);
  const FrameHeader::Camera& c = h.camera;
  for (int i = 0; i < 3; ++i) Store<float>(out, kCameraPosition + 4 * i, c.p_world_cam[i]);
  for (int i = 0; i < 4; ++i) Store<float>(out, kCameraOrientation + 4 * i, c.q_world_cam_xyzw[i]);
  const float intrinsics[4] = {c.fx, c.fy, c.cx, c.cy};
  for (int i = 0; i < 4; ++i) Store<float>(out, kIntrinsics + 4 * i, intrinsics[i]);
  for (int i = 0; i < 3; ++i) Store<float>(out, kRovPosition + 4 * i, c.p_world_rov[i]);
  Store<float>(out, kAltitude, c.altitude_m);
}

Expected<FrameHeader> ParseFrameHeader(const uint8_t* data, size_t size) {
  using namespace offsets;
  if (size < kFrameHeaderBytes) {
    return Error{"bad_frame", "binary frame shorter than its " + std::to_string(kFrameHeaderBytes) +
                                  "-byte header"};
  }
  if (Load<uint32_t>(data, kMagic) != kFrameMagic) return Error{"bad_frame", "bad magic"};
  const uint16_t version = Load<uint16_t>(data, kVersion);
  if (version != kFrameVersion) {
    return Error{"bad_frame", "frame version " + std::to_string(version) + ", expected " +
                                  std::to_string(kFrameVersion)};
  }
  if (Load<uint16_t>(data, kHeaderBytes) != kFrameHeaderBytes) {
    return Error{"bad_frame", "header size field disagrees with version 2"};
  }
  FrameHeader h;
  h.seq = Load<uint32_t>(data, kSeq);
  const uint8_t mode = Load<uint8_t>(data, kMode);
  if (mode > static_cast<uint8_t>(ViewMode::kFollow)) return Error{"bad_frame", "unknown mode"};
  h.mode = static_cast<ViewMode>(mode);
  h.quality = Load<uint8_t>(data, kQuality);
  h.flags = Load<uint16_t>(data, kFlags);
  h.frame_number = Load<uint64_t>(data, kFrameNumber);
  h.scene_version = Load<uint64_t>(data, kSceneVersion);
  h.capture_time_ns = Load<uint64_t>(data, kCaptureTimeNs);
  h.view_received_ns = Load<uint64_t>(data, kViewReceivedNs);
  h.sent_ns = Load<uint64_t>(data, kSentNs);
  h.render_ms = Load<float>(data, kRenderMs);
  h.encode_ms = Load<float>(data, kEncodeMs);
  h.width = Load<uint16_t>(data, kWidth);
  h.height = Load<uint16_t>(data, kHeight);
  h.jpeg_bytes = Load<uint32_t>(data, kJpegBytes);
  FrameHeader::Camera& c = h.camera;
  for (int i = 0; i < 3; ++i) c.p_world_cam[i] = Load<float>(data, kCameraPosition + 4 * i);
  for (int i = 0; i < 4; ++i) c.q_world_cam_xyzw[i] = Load<float>(data, kCameraOrientation + 4 * i);
  c.fx = Load<float>(data, kIntrinsics);
  c.fy = Load<float>(data, kIntrinsics + 4);
  c.cx = Load<float>(data, kIntrinsics + 8);
  c.cy = Load<float>(data, kIntrinsics + 12);
  for (int i = 0; i < 3; ++i) c.p_world_rov[i] = Load<float>(data, kRovPosition + 4 * i);
  c.altitude_m = Load<float>(data, kAltitude);
  if (size - kFrameHeaderBytes != h.jpeg_bytes) {
    return Error{"bad_frame", "jpeg_bytes " + std::to_string(h.jpeg_bytes) + " but " +
                                  std::to_string(size - kFrameHeaderBytes) + " bytes follow"};
  }
  return h;
}

}  // namespace egoexo::proto
