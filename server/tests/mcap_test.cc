#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "mcap_export.h"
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

}  // namespace
}  // namespace egoexo::server
