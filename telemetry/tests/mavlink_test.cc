#include "egoexo/telemetry/mavlink.h"

#include <gtest/gtest.h>

#include <random>
#include <variant>

namespace egoexo::telemetry {
namespace {

std::vector<uint8_t> AttitudeFrame(uint8_t sysid, float roll, int version = 2, uint8_t seq = 0) {
  Attitude a;
  a.time_boot_ms = 1234;
  a.roll_rad = roll;
  a.pitch_rad = -0.25f;
  a.yaw_rad = 3.0f;
  return EncodeFrame(kAttitude, Payload(a), sysid, 1, seq, version);
}

TEST(Mavlink, CrcIsMcrf4xx) {
  // The CRC-16/MCRF4XX check value (the CRC catalogue's "123456789").
  const std::string check = "123456789";
  EXPECT_EQ(CrcAccumulate(0xFFFF, reinterpret_cast<const uint8_t*>(check.data()), check.size()),
            0x6F91);
}

TEST(Mavlink, RoundTripsEveryMessageInBothVersions) {
  for (int version : {1, 2}) {
    MavlinkParser parser(1);
    DistanceSensor d;
    d.current_distance_cm = 412;
    d.min_distance_cm = 30;
    d.max_distance_cm = 3000;
    d.orientation = 25;
    GlobalPositionInt g;
    g.relative_alt_mm = -5123;
    VfrHud v;
    v.alt_m = -5.1f;
    ScaledPressure p;
    p.press_abs_hpa = 1513.25f;
    std::vector<uint8_t> bytes;
    for (const auto& f :
         {AttitudeFrame(1, 0.5f, version),
          EncodeFrame(kDistanceSensor, Payload(d), 1, 1, 1, version),
          EncodeFrame(kGlobalPositionInt, Payload(g), 1, 1, 2, version),
          EncodeFrame(kVfrHud, Payload(v), 1, 1, 3, version),
          EncodeFrame(kScaledPressure2, Payload(p), 1, 1, 4, version),
          EncodeFrame(kHeartbeat, Payload(Heartbeat{0, 12, 3, 0, 4}), 1, 1, 5, version)})
      bytes.insert(bytes.end(), f.begin(), f.end());
    const auto frames = parser.FeedDatagram(bytes.data(), bytes.size());
    ASSERT_EQ(frames.size(), 6u) << "version " << version << ": " << parser.stats().Describe();
    EXPECT_EQ(frames[0].version, version);
    const auto a = std::get<Attitude>(*Decode(frames[0]));
    EXPECT_FLOAT_EQ(a.roll_rad, 0.5f);
    EXPECT_FLOAT_EQ(a.pitch_rad, -0.25f);
    EXPECT_EQ(a.time_boot_ms, 1234u);
    const auto ds = std::get<DistanceSensor>(*Decode(frames[1]));
    EXPECT_EQ(ds.current_distance_cm, 412);
    EXPECT_EQ(ds.orientation, 25);
    EXPECT_EQ(std::get<GlobalPositionInt>(*Decode(frames[2])).relative_alt_mm, -5123);
    EXPECT_FLOAT_EQ(std::get<VfrHud>(*Decode(frames[3])).alt_m, -5.1f);
    const auto sp = std::get<ScaledPressure>(*Decode(frames[4]));
    EXPECT_EQ(sp.index, 2);
    EXPECT_FLOAT_EQ(sp.press_abs_hpa, 1513.25f);
    EXPECT_EQ(std::get<Heartbeat>(*Decode(frames[5])).type, 12);
  }
}

TEST(Mavlink, Version2TruncatesTrailingZerosAndTheParserRestoresThem) {
  Attitude a;  // yaw and the rates are 0: the wire payload ends after pitch
  a.roll_rad = 0.1f;
  a.pitch_rad = 0.2f;
  const auto bytes = EncodeFrame(kAttitude, Payload(a), 1, 1, 0);
  EXPECT_EQ(bytes[1], 12u);  // payload length on the wire
  MavlinkParser parser;
  const auto frames = parser.FeedDatagram(bytes.data(), bytes.size());
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].payload.size(), 28u);
  EXPECT_FLOAT_EQ(std::get<Attitude>(*Decode(frames[0])).yaw_rad, 0.0f);
}

TEST(Mavlink, DropsCrcFailuresAndFindsTheNextFrame) {
  auto bad = AttitudeFrame(1, 0.5f);
  bad[12] ^= 0x40;  // a payload bit
  const auto good = AttitudeFrame(1, 0.7f);
  std::vector<uint8_t> bytes = bad;
  bytes.insert(bytes.end(), good.begin(), good.end());
  MavlinkParser parser;
  const auto frames = parser.FeedDatagram(bytes.data(), bytes.size());
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_FLOAT_EQ(std::get<Attitude>(*Decode(frames[0])).roll_rad, 0.7f);
  EXPECT_EQ(parser.stats().crc_failed, 1u);
}

TEST(Mavlink, AWrongCrcExtraFailsTheCrc) {
  // The same bytes announced as another known message: the CRC_EXTRA differs, so the CRC fails.
  auto frame = AttitudeFrame(1, 0.5f);
  frame[7] = kVfrHud;
  MavlinkParser parser;
  EXPECT_TRUE(parser.FeedDatagram(frame.data(), frame.size()).empty());
  EXPECT_EQ(parser.stats().crc_failed, 1u);
}

TEST(Mavlink, DropsTruncatedFramesAndOtherSystems) {
  const auto frame = AttitudeFrame(1, 0.5f);
  MavlinkParser parser(1);
  EXPECT_TRUE(parser.FeedDatagram(frame.data(), frame.size() - 3).empty());
  EXPECT_EQ(parser.stats().truncated, 1u);
  const auto other = AttitudeFrame(255, 0.5f);  // a ground station
  EXPECT_TRUE(parser.FeedDatagram(other.data(), other.size()).empty());
  EXPECT_EQ(parser.stats().other_system, 1u);
  MavlinkParser any(0);
  EXPECT_EQ(any.FeedDatagram(other.data(), other.size()).size(), 1u);
}

TEST(Mavlink, SkipsUnknownMessagesWholeAndKeepsSignedFrames) {
  std::vector<uint8_t> unknown =
      EncodeFrame(/*SERVO_OUTPUT_RAW*/ 36, std::vector<uint8_t>(21, 7), 1, 1, 0);
  auto signed_frame = AttitudeFrame(1, 0.25f);
  signed_frame[2] = 0x01;  // incompat flag: signed; the CRC covers the flag
  signed_frame.resize(signed_frame.size() - 2);
  uint16_t crc = CrcAccumulate(0xFFFF, signed_frame.data() + 1, signed_frame.size() - 1);
  const uint8_t extra = MessageInfo(kAttitude)->crc_extra;
  crc = CrcAccumulate(crc, &extra, 1);
  signed_frame.push_back(crc & 0xFF);
  signed_frame.push_back(crc >> 8);
  signed_frame.insert(signed_frame.end(), 13, 0xAB);  // link id, timestamp, signature
  std::vector<uint8_t> bytes = unknown;
  bytes.insert(bytes.end(), signed_frame.begin(), signed_frame.end());
  MavlinkParser parser;
  const auto frames = parser.FeedDatagram(bytes.data(), bytes.size());
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(parser.stats().unknown_id, 1u);
  EXPECT_EQ(parser.stats().signed_frames, 1u);
}

TEST(Mavlink, AStreamInPiecesOfOneByteGivesTheSameFrames) {
  std::vector<uint8_t> bytes = {0x00, 0x13};  // garbage first
  for (uint8_t i = 0; i < 20; ++i) {
    const auto f = AttitudeFrame(1, 0.01f * i, i % 2 ? 1 : 2, i);
    bytes.insert(bytes.end(), f.begin(), f.end());
  }
  MavlinkParser parser;
  size_t n = 0;
  for (uint8_t b : bytes) n += parser.Feed(&b, 1).size();
  EXPECT_EQ(n, 20u);
  EXPECT_EQ(parser.stats().garbage_bytes, 2u);
}

TEST(Mavlink, RandomBytesGiveNoFrames) {
  std::mt19937 rng(21);
  std::vector<uint8_t> bytes(1 << 20);
  for (auto& b : bytes) b = static_cast<uint8_t>(rng());
  MavlinkParser parser(0);
  size_t frames = 0;
  for (size_t at = 0; at < bytes.size(); at += 1500)
    frames +=
        parser.FeedDatagram(bytes.data() + at, std::min<size_t>(1500, bytes.size() - at)).size();
  // Each candidate passes a 16-bit CRC by chance with p = 1/65536: about 8,000 start bytes here.
  EXPECT_LE(frames, 2u) << parser.stats().Describe();
  EXPECT_GT(parser.stats().garbage_bytes, 0u);
}

}  // namespace
}  // namespace egoexo::telemetry
