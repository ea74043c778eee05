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
inline constexpr uint16_t kFrameVersion = 1;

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
inline constexpr size_t kEnd = 72;
}  // namespace offsets

inline constexpr size_t kFrameHeaderBytes = 72;
static_assert(offsets::kEnd == kFrameHeaderBytes, "header layout and size disagree");
static_assert(offsets::kJpegBytes + sizeof(uint32_t) == offsets::kEnd, "last field must end it");

// Writes the header into `out[0, kFrameHeaderBytes)`.
void SerializeFrameHeader(const FrameHeader& header, uint8_t* out);

// Parses a whole binary message (header + JPEG); checks magic, version, sizes.
Expected<FrameHeader> ParseFrameHeader(const uint8_t* data, size_t size);

}  // namespace egoexo::proto
