#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "egoexo/renderer/jpeg.h"
#include "mcap_export.h"
#include "mcap_reader.h"
#include "mcap_recording.h"
#include "mcap_writer.h"

namespace egoexo::server {
namespace {

TEST(Crc32, MatchesTheStandardCheckValue) {
  EXPECT_EQ(Crc32("123456789", 9), 0xCBF43926u);  // CRC-32/ISO-HDLC's check value
  // Continuing a CRC is the CRC of the concatenation.
  EXPECT_EQ(Crc32("6789", 4, Crc32("12345", 5)), 0xCBF43926u);
  EXPECT_EQ(Crc32("", 0), 0u);
}

TEST(Base64, MatchesRfc4648) {
  EXPECT_EQ(Base64(""), "");
  EXPECT_EQ(Base64("f"), "Zg==");
  EXPECT_EQ(Base64("fo"), "Zm8=");
  EXPECT_EQ(Base64("foo"), "Zm9v");
  EXPECT_EQ(Base64("foob"), "Zm9vYg==");
  EXPECT_EQ(Base64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(Base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(Base64(std::string("\xff\x00\x80", 3)), "/wCA");
}

TEST(Base64, DecodesWhatItEncodesAndRejectsWhatIsNotBase64) {
  std::string all;
  for (int i = 0; i < 256; ++i) all.push_back(static_cast<char>(i));
  for (size_t n : {0, 1, 2, 3, 4, 255, 256}) {
    const std::string bytes = all.substr(0, n);
    EXPECT_EQ(FromBase64(Base64(bytes)).value_or("?"), bytes) << n;
  }
  EXPECT_FALSE(FromBase64("Zg="));       // not a multiple of 4
  EXPECT_FALSE(FromBase64("Z!=="));      // not in the alphabet
  EXPECT_FALSE(FromBase64("Zg==Zm9v"));  // data after the padding
  EXPECT_FALSE(FromBase64("Z=g="));
}

TEST(TileKeyOf, ReadsTheIdsTileIdWrites) {
  for (const int64_t key :
       {int64_t{0}, (int64_t{3} << 32) | 7u, (int64_t{-2} << 32) | uint32_t(-5)}) {
    EXPECT_EQ(TileKeyOf(TileId(key)), key) << TileId(key);
  }
  EXPECT_EQ(TileKeyOf("-2_-5"), (int64_t{-2} << 32) | uint32_t(-5));  // a recording's file stem
  EXPECT_FALSE(TileKeyOf("tile_3"));
  EXPECT_FALSE(TileKeyOf("tile_3_x"));
  EXPECT_FALSE(TileKeyOf("rocks"));
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The file's frame: the magic at both ends, and a footer whose summary start points at the
// schema group. (Files are read whole by @mcap/core in tests/integration/mcap.test.mjs.)
TEST(McapWriter, WritesTheMagicChunksAndAFooterThatFindsTheSummary) {
  const std::string path = ::testing::TempDir() + "/writer_test.mcap";
  std::remove(path.c_str());
  McapWriter::Options options;
  options.chunk_bytes = 1;  // every message closes its chunk
  McapWriter w(options);
  ASSERT_TRUE(w.Open(path)) << w.error();
  const uint16_t schema = w.AddSchema("egoexo.Test", "jsonschema", "{}");
  const uint16_t channel = w.AddChannel(schema, "/test", "json");
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(w.Write(channel, 1000 * i, 1000 * i, "{\"i\":1}"));
  EXPECT_FALSE(w.Write(99, 0, 0, "{}"));  // an unknown channel is an error, and it sticks
  EXPECT_NE(w.error().find("unknown channel"), std::string::npos);
  EXPECT_FALSE(w.Close());
  std::remove(path.c_str());

  McapWriter ok(options);
  ASSERT_TRUE(ok.Open(path));
  const uint16_t c = ok.AddChannel(ok.AddSchema("egoexo.Test", "jsonschema", "{}"), "/t", "json");
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(ok.Write(c, 1000 * i, 1000 * i, "{}"));
  ASSERT_TRUE(ok.Close()) << ok.error();
  const std::string bytes = Slurp(path);
  const std::string magic("\x89MCAP0\r\n", 8);
  ASSERT_GT(bytes.size(), 2 * magic.size() + 29);
  EXPECT_EQ(bytes.substr(0, 8), magic);
  EXPECT_EQ(bytes.substr(bytes.size() - 8), magic);
  const size_t footer = bytes.size() - 8 - 29;  // opcode, length, 8 + 8 + 4
  EXPECT_EQ(static_cast<uint8_t>(bytes[footer]), 0x02);
  uint64_t summary_start = 0;
  for (int k = 7; k >= 0; --k)
    summary_start = (summary_start << 8) | static_cast<uint8_t>(bytes[footer + 9 + k]);
  ASSERT_LT(summary_start, footer);
  EXPECT_EQ(static_cast<uint8_t>(bytes[summary_start]), 0x03);  // the schemas come first
  EXPECT_EQ(ok.messages(), 3u);
  // Nothing is overwritten.
  McapWriter again;
  EXPECT_FALSE(again.Open(path));
  EXPECT_NE(again.error().find("cannot create"), std::string::npos);
  std::remove(path.c_str());
}

// A file of `n` messages on one channel, a chunk every `chunk_bytes`.
std::string WriteTestFile(const std::string& name, int n, size_t chunk_bytes) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::remove(path.c_str());
  McapWriter::Options options;
  options.chunk_bytes = chunk_bytes;
  McapWriter w(options);
  EXPECT_TRUE(w.Open(path)) << w.error();
  const uint16_t c = w.AddChannel(w.AddSchema("egoexo.Test", "jsonschema", "{}"), "/t", "json");
  for (int i = 0; i < n; ++i)
    EXPECT_TRUE(w.Write(c, 1000 * i, 1000 * i, "{\"i\":" + std::to_string(i) + "}"));
  EXPECT_TRUE(w.Close()) << w.error();
  return path;
}

struct ReadBack {
  std::vector<std::string> data;
  std::vector<McapReader::Location> where;
  McapReader::Scan scan;
  std::string error;
};
ReadBack ReadTestFile(const std::string& path) {
  ReadBack out;
  auto reader = McapReader::Open(path);
  if (!reader.ok()) {
    out.error = reader.error().message;
    return out;
  }
  auto scan = reader.value()->ReadAll([&](const McapReader::Message& m) {
    out.data.emplace_back(m.data);
    out.where.push_back(m.where);
  });
  if (!scan.ok()) {
    out.error = scan.error().message;
    return out;
  }
  out.scan = scan.value();
  // Every message again from where it was found (how the replay loads frames).
  for (size_t i = 0; i < out.where.size(); ++i) {
    auto again = reader.value()->MessageAt(out.where[i]);
    EXPECT_TRUE(again.ok());
    if (again.ok()) {
      EXPECT_EQ(again.value(), out.data[i]);
    }
  }
  return out;
}

TEST(McapReader, ReadsBackEveryMessageTheWriterWrote) {
  for (const size_t chunk_bytes : {size_t{1}, size_t{64}, size_t{1} << 20}) {
    const ReadBack r = ReadTestFile(WriteTestFile("reader_test.mcap", 20, chunk_bytes));
    ASSERT_EQ(r.error, "");
    EXPECT_TRUE(r.scan.complete);
    ASSERT_EQ(r.data.size(), 20u);
    for (int i = 0; i < 20; ++i) EXPECT_EQ(r.data[i], "{\"i\":" + std::to_string(i) + "}");
  }
}

TEST(McapReader, ACutOffFileReadsUpToItsLastCompleteChunk) {
  const std::string path = WriteTestFile("cut_test.mcap", 20, 1);  // a chunk per message
  const std::string bytes = Slurp(path);
  // Cut in the middle of the data: the complete chunks before the cut are read.
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 3);
  const ReadBack r = ReadTestFile(path);
  ASSERT_EQ(r.error, "");
  EXPECT_FALSE(r.scan.complete);
  EXPECT_NE(r.scan.ended_early.find("cut off"), std::string::npos) << r.scan.ended_early;
  EXPECT_GT(r.data.size(), 2u);
  EXPECT_LT(r.data.size(), 20u);
  for (size_t i = 0; i < r.data.size(); ++i)
    EXPECT_EQ(r.data[i], "{\"i\":" + std::to_string(i) + "}");
}

TEST(McapReader, ADamagedChunkIsAnErrorNamingItsCrc) {
  const std::string path = WriteTestFile("crc_test.mcap", 20, size_t{1} << 20);
  std::string bytes = Slurp(path);
  const size_t at = bytes.find("{\"i\":7}");
  ASSERT_NE(at, std::string::npos);
  bytes[at + 5] = '8';  // one byte of one message
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  const ReadBack r = ReadTestFile(path);
  EXPECT_NE(r.error.find("fails its CRC-32"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find(path), std::string::npos) << r.error;
}

TEST(McapReader, NamesWhatIsNotAnMcapFile) {
  const std::string path = ::testing::TempDir() + "/not.mcap";
  std::ofstream(path, std::ios::binary | std::ios::trunc) << "frame,t_s\n";
  EXPECT_NE(ReadTestFile(path).error.find("is not an MCAP file"), std::string::npos);
  EXPECT_NE(ReadTestFile(::testing::TempDir()).error.find("not a regular file"), std::string::npos);
  // A record whose length claims more than the file: cut off, not a crash or a huge allocation.
  std::string bytes = Slurp(WriteTestFile("huge.mcap", 3, 1));
  size_t chunk = 8;  // the first chunk record, walking the records from the magic
  while (chunk + 9 <= bytes.size() && bytes[chunk] != '\x06') {
    uint64_t length = 0;
    for (int i = 0; i < 8; ++i) length |= uint64_t(uint8_t(bytes[chunk + 1 + i])) << (8 * i);
    chunk += 9 + length;
  }
  ASSERT_LT(chunk + 9, bytes.size());
  for (int i = 0; i < 8; ++i) bytes[chunk + 1 + i] = '\x7f';
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  const ReadBack r = ReadTestFile(path);
  ASSERT_EQ(r.error, "");
  EXPECT_FALSE(r.scan.complete);
  EXPECT_TRUE(r.data.empty());
}

// A file of one channel of `schema` whose only message is `data`.
std::string OneMessageFile(const std::string& name, const std::string& schema,
                           const std::string& data) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::remove(path.c_str());
  McapWriter w;
  EXPECT_TRUE(w.Open(path));
  const uint16_t c = w.AddChannel(w.AddSchema(schema, "jsonschema", "{}"), "/x", "json");
  EXPECT_TRUE(w.Write(c, 1, 1, data));
  EXPECT_TRUE(w.Close());
  return path;
}

std::string ReplayError(const std::string& path) {
  try {
    ReadMcapRecording(path, Isometry3::Identity());
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ReadMcapRecording, RefusesMessagesThatWouldExhaustTheStackOrHaveFieldsOfAnotherType) {
  // 100,000 nested arrays: copying such a value recurses once per level.
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_NE(ReplayError(OneMessageFile("deep.mcap", "foxglove.CameraCalibration", deep))
                .find("nested deeper than 64 levels"),
            std::string::npos);
  // Fields of other types than the schema's: named, never a crash (json's type errors).
  for (const std::string& calibration :
       {std::string(R"({"width":64,"height":48,"K":[40,0,32,0,40,24,0,0,1],"D":7,)"
                    R"("distortion_model":"plumb_bob"})"),
        std::string(R"({"width":64,"height":48,"K":[40,0,32,0,40,24,0,0,1],"D":["a"]})"),
        std::string(R"({"width":"64","height":48,"K":[40,0,32,0,40,24,0,0,1]})"),
        std::string(R"({"width":64,"height":48,"K":7})")}) {
    const std::string error =
        ReplayError(OneMessageFile("types.mcap", "foxglove.CameraCalibration", calibration));
    EXPECT_NE(error.find("types.mcap"), std::string::npos) << calibration << ": " << error;
  }
}

TEST(ReadMcapRecording, NamesATileThatIsNotUsable) {
  // A whole file (a calibration, a frame) and one bad tile on /ground/tiles.
  const std::string path = ::testing::TempDir() + "/tiles.mcap";
  JpegCodec codec;
  std::vector<uint8_t> jpeg;
  codec.Encode(ImageRgb8(64, 48), 80, &jpeg);
  const std::string calibration =
      R"({"width":64,"height":48,"K":[40,0,32,0,40,24,0,0,1],"D":[0,0,0,0,0],)"
      R"("distortion_model":"plumb_bob"})";
  const std::string frame =
      R"({"format":"jpeg","data":")" + Base64(std::string(jpeg.begin(), jpeg.end())) + R"("})";
  for (const std::string& tile :
       {std::string(R"({"entities":[{"id":"tile_0_0","triangles":[{"points":[{"x":1e39,"y":0,)"
                    R"("z":0}],"indices":[0,0,0]}]}]})"),
        std::string(R"({"entities":[{"id":"tile_0_0","triangles":[{"points":[{"x":0,"y":0,)"
                    R"("z":0}],"indices":[0,0,1]}]}]})"),
        std::string(R"({"entities":[{"id":"tile_0_0","triangles":[{"pose":{"position":7},)"
                    R"("points":[],"indices":[]}]}]})")}) {
    std::remove(path.c_str());
    McapWriter w;
    ASSERT_TRUE(w.Open(path));
    const auto channel = [&](const char* schema, const char* topic) {
      return w.AddChannel(w.AddSchema(schema, "jsonschema", "{}"), topic, "json");
    };
    const uint16_t cal = channel("foxglove.CameraCalibration", "/camera/calibration");
    const uint16_t img = channel("foxglove.CompressedImage", "/camera/image");
    const uint16_t tiles = channel("foxglove.SceneUpdate", "/ground/tiles");
    ASSERT_TRUE(w.Write(cal, 1, 1, calibration) && w.Write(img, 2, 2, frame) &&
                w.Write(tiles, 3, 3, tile));
    ASSERT_TRUE(w.Close());
    const std::string error = ReplayError(path);
    EXPECT_NE(error.find("tile tile_0_0"), std::string::npos) << tile << ": " << error;
  }
}

}  // namespace
}  // namespace egoexo::server
