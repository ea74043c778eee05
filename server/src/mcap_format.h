// The MCAP format's constants (mcap.dev/spec, version 0), shared by mcap_writer.cc and
// mcap_reader.cc. Internal to the server library.
#pragma once

#include <cstddef>
#include <cstdint>

namespace egoexo::server::mcap {

// The format's magic (spec: "Magic"), at both ends of the file.
constexpr char kMagic[] = "\x89MCAP0\r\n";
constexpr size_t kMagicSize = 8;
constexpr size_t kRecordHead = 9;  // every record: a uint8 opcode, a uint64 content length

// Record opcodes (spec: "Records").
enum Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

}  // namespace egoexo::server::mcap
