// Binary frame header: every binary WebSocket message from the server is this fixed
// little-endian header followed by exactly `jpeg_bytes` bytes of one JPEG image.
// proto/README.md documents the layout; proto/js/protocol.js parses it in the browser.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "egoexo/common/error.h"

namespace egoexo::proto {

inline constexpr uint32_t kFrameMagic = 0x46584745;  // bytes "EGXF" in little-endian order
// Version 2 (issue 23) appends the camera that drew the frame, so that a page can draw orbit
// cues (grid, rings, drop line) registered with the picture.
inline constexpr uint16_t kFrameVersion = 2;
inline constexpr uint16_t kFrameFlagCamera = 1;  // flags bit 0: `camera` below is valid
// Bit 1: a trailing frame whose past camera is inside or beside the vehicle (the buffer holds no
// frame far enough back yet): the past frame is shown without the vehicle drawn into it.
inline constexpr uint16_t kFrameFlagVehicleHidden = 2;
// Bit 2: rendered with fewer pixels than the view asked for (dynamic resolution: the server was
// behind while the view moved; width and height say how many). A still view's frame never is.
inline constexpr uint16_t kFrameFlagReduced = 4;

// View modes, as sent in the header's `mode` byte.
enum class ViewMode : uint8_t { kEgo = 0, kEob = 1, kOrbit = 2, kFollow = 3 };

struct FrameHeader {
  uint32_t seq = 0;  // the `seq` of the client's view message this frame answers
  ViewMode mode = ViewMode::kOrbit;
  uint8_t quality = 0;             // JPEG quality used, 1-100
  uint16_t flags = 0;              // reserved, 0
  uint64_t frame_number = 0;       // the server's render counter for this session's frames
  uint64_t scene_version = 0;      // the scene snapshot this frame shows
  uint64_t capture_time_ns = 0;    // wall clock (Unix ns) of the scene state shown
  uint64_t view_received_ns = 0;   // wall clock when the server received view `seq`
  uint64_t sent_ns = 0;            // wall clock when the frame was handed to the network thread
  float render_ms = 0;             // time spent rendering this image
  float encode_ms = 0;             // time spent JPEG-encoding it
  uint16_t width = 0, height = 0;  // image size, pixels
  uint32_t jpeg_bytes = 0;         // bytes of JPEG after the header
  // The camera that drew this frame (flags & kFrameFlagCamera; orbit frames, and trailing frames:
  // the past camera, its intrinsics before lens distortion): its pose in the
  // world (OpenCV axes: x right, y down, z forward; world z up, metres), its pinhole intrinsics
  // in this image's pixels, the ROV's position it drew, and the camera's altitude above the
  // ground then (metres, NaN when unknown).
  struct Camera {
    float p_world_cam[3] = {0, 0, 0};
    float q_world_cam_xyzw[4] = {0, 0, 0, 1};  // camera -> world rotation
    float fx = 0, fy = 0, cx = 0, cy = 0;      // pixels
    float p_world_rov[3] = {0, 0, 0};
    float altitude_m = 0;
  } camera;
};

// Byte offsets of each field in the serialized header (little-endian).
namespace offsets {
inline constexpr size_t kMagic = 0;            // u32
inline constexpr size_t kVersion = 4;          // u16
inline constexpr size_t kHeaderBytes = 6;      // u16
inline constexpr size_t kSeq = 8;              // u32
inline constexpr size_t kMode = 12;            // u8
inline constexpr size_t kQuality = 13;         // u8
inline constexpr size_t kFlags = 14;           // u16
inline constexpr size_t kFrameNumber = 16;     // u64
inline constexpr size_t kSceneVersion = 24;    // u64
inline constexpr size_t kCaptureTimeNs = 32;   // u64
inline constexpr size_t kViewReceivedNs = 40;  // u64
inline constexpr size_t kSentNs = 48;          // u64
inline constexpr size_t kRenderMs = 56;        // f32
inline constexpr size_t kEncodeMs = 60;        // f32
inline constexpr size_t kWidth = 64;           // u16
inline constexpr size_t kHeight = 66;          // u16
inline constexpr size_t kJpegBytes = 68;       // u32
// Version 2: the camera (f32 each).
inline constexpr size_t kCameraPosition = 72;     // 3 x f32, p_world_cam
inline constexpr size_t kCameraOrientation = 84;  // 4 x f32, q_world_cam (x, y, z, w)
inline constexpr size_t kIntrinsics = 100;        // 4 x f32, fx fy cx cy
inline constexpr size_t kRovPosition = 116;       // 3 x f32, p_world_rov
inline constexpr size_t kAltitude = 128;          // f32, metres (NaN: unknown)
inline constexpr size_t kEnd = 132;
}  // namespace offsets

inline constexpr size_t kFrameHeaderBytes = 132;
static_assert(offsets::kEnd == kFrameHeaderBytes, "header layout and size disagree");
static_assert(offsets::kAltitude + sizeof(float) == offsets::kEnd, "last field must end it");

// Writes the header into `out[0, kFrameHeaderBytes)`.
void SerializeFrameHeader(const FrameHeader& header, uint8_t* out);

// Parses a whole binary message (header + JPEG); checks magic, version, sizes.
Expected<FrameHeader> ParseFrameHeader(const uint8_t* data, size_t size);

}  // namespace egoexo::proto
