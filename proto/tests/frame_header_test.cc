#include "egoexo/proto/frame_header.h"

#include <gtest/gtest.h>

#include <vector>

namespace egoexo::proto {
namespace {

FrameHeader Example() {
  FrameHeader h;
  h.seq = 0xA1B2C3D4u;
  h.mode = ViewMode::kOrbit;
  h.quality = 85;
  h.frame_number = 1234567890123ull;
  h.scene_version = 42;
  h.capture_time_ns = 1765600000123456789ull;
  h.view_received_ns = 1765600000223456789ull;
  h.sent_ns = 1765600000323456789ull;
  h.render_ms = 9.5f;
  h.encode_ms = 0.75f;
  h.width = 640;
  h.height = 480;
  h.jpeg_bytes = 3;
  h.flags = kFrameFlagCamera;
  h.camera.p_world_cam[2] = -2.5f;
  h.camera.q_world_cam_xyzw[0] = 0.5f;
  h.camera.fx = 500;
  h.camera.cy = 239.5f;
  h.camera.p_world_rov[1] = 7.25f;
  h.camera.altitude_m = 1.5f;
  return h;
}

TEST(FrameHeader, RoundTrips) {
  std::vector<uint8_t> buf(kFrameHeaderBytes + 3, 0xFF);
  SerializeFrameHeader(Example(), buf.data());
  const auto parsed = ParseFrameHeader(buf.data(), buf.size());
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  EXPECT_EQ(parsed->seq, 0xA1B2C3D4u);
  EXPECT_EQ(parsed->frame_number, 1234567890123ull);
  EXPECT_EQ(parsed->capture_time_ns, 1765600000123456789ull);
  EXPECT_EQ(parsed->sent_ns, 1765600000323456789ull);
  EXPECT_FLOAT_EQ(parsed->render_ms, 9.5f);
  EXPECT_EQ(parsed->width, 640);
  EXPECT_EQ(parsed->height, 480);
  EXPECT_EQ(parsed->quality, 85);
  EXPECT_EQ(parsed->flags, kFrameFlagCamera);
  EXPECT_EQ(parsed->camera.p_world_cam[2], -2.5f);
  EXPECT_EQ(parsed->camera.q_world_cam_xyzw[0], 0.5f);
  EXPECT_EQ(parsed->camera.fx, 500);
  EXPECT_EQ(parsed->camera.cy, 239.5f);
  EXPECT_EQ(parsed->camera.p_world_rov[1], 7.25f);
  EXPECT_EQ(parsed->camera.altitude_m, 1.5f);
}

TEST(FrameHeader, IsLittleEndianAtTheDocumentedOffsets) {
  std::vector<uint8_t> buf(kFrameHeaderBytes + 3);
  SerializeFrameHeader(Example(), buf.data());
  EXPECT_EQ(std::string(buf.begin(), buf.begin() + 4), "EGXF");
  EXPECT_EQ(buf[offsets::kVersion], 2);
  EXPECT_EQ(buf[offsets::kHeaderBytes], kFrameHeaderBytes);
  EXPECT_EQ(buf[offsets::kSeq + 0], 0xD4);  // least significant byte first
  EXPECT_EQ(buf[offsets::kSeq + 3], 0xA1);
  EXPECT_EQ(buf[offsets::kWidth] | buf[offsets::kWidth + 1] << 8, 640);
  EXPECT_EQ(buf[offsets::kMode], static_cast<uint8_t>(ViewMode::kOrbit));
}

TEST(FrameHeader, RejectsBadMagicShortBuffersAndWrongLengths) {
  std::vector<uint8_t> buf(kFrameHeaderBytes + 3);
  SerializeFrameHeader(Example(), buf.data());
  EXPECT_FALSE(ParseFrameHeader(buf.data(), kFrameHeaderBytes - 1).ok());
  EXPECT_FALSE(ParseFrameHeader(buf.data(), buf.size() - 1).ok());  // jpeg_bytes disagrees
  buf[0] = 'X';
  const auto bad = ParseFrameHeader(buf.data(), buf.size());
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, "bad_frame");
}

}  // namespace
}  // namespace egoexo::proto
