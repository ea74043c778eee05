// An MCAP file writer (issue 25), from the published specification (mcap.dev/spec, version 0
// of the format): the magic, a header, the data section in uncompressed chunks, each followed by
// its message indexes, a data end record, and a summary section (schemas, channels,
// statistics, chunk indexes, with summary offsets) so that a reader can seek by time, then the
// footer and the magic again. CRC32s of every chunk, of the data section and of the summary.
//
// Debian packages no MCAP library; the tests read the files with an independent reader (npm's
// @mcap/core). Schemas, channels and messages are written as given: which schemas and topics
// the project uses is mcap_export.h's concern (proto/MCAP.md).
//
// Errors are values: a failed write (a full disk) makes every later call fail and error() say
// why; the file is then incomplete. Threading: one thread per writer.
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace egoexo::server {

// CRC-32 (IEEE 802.3, as zlib's crc32) of `size` bytes, continuing from `crc` (0 to start).
uint32_t Crc32(const void* data, size_t size, uint32_t crc = 0);

class McapWriter {
 public:
  struct Options {
    size_t chunk_bytes = size_t{1} << 20;  // a chunk is closed once its records reach this size
    std::string profile;                   // the header's profile ("": none; "ros2" etc.)
  };

  McapWriter() = default;
  explicit McapWriter(const Options& options) : options_(options) {}
  ~McapWriter();  // closes the file without a summary if Close() was not called
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // Creates `path` (it must not exist: nothing is overwritten) and writes the magic and header.
  bool Open(const std::string& path);
  // A schema (`encoding` e.g. "jsonschema"; `data` its text) and a channel of it; ids from 1.
  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  uint16_t AddChannel(uint16_t schema_id, const std::string& topic,
                      const std::string& message_encoding,
                      const std::map<std::string, std::string>& metadata = {});
  // One message; times in nanoseconds since the Unix epoch (or since any fixed origin).
  bool Write(uint16_t channel_id, uint64_t log_time_ns, uint64_t publish_time_ns,
             const std::string& data);
  // Writes the last chunk, the summary and the footer, and closes the file.
  bool Close();

  const std::string& error() const { return error_; }
  uint64_t messages() const { return message_count_; }
  uint64_t bytes_written() const { return offset_; }

 private:
  struct Schema {
    uint16_t id;
    std::string name, encoding, data;
  };
  struct Channel {
    uint16_t id, schema_id;
    std::string topic, message_encoding;
    std::map<std::string, std::string> metadata;
  };
  struct ChunkIndex {
    uint64_t start_ns, end_ns, chunk_offset, chunk_length;
    std::map<uint16_t, uint64_t> index_offsets;  // channel -> its message index record
    uint64_t index_length, records_size;
  };

  bool Emit(const std::string& bytes);  // to the file, counting the offset and the data CRC
  bool FlushChunk();
  bool Fail(const std::string& what);

  Options options_;
  std::FILE* file_ = nullptr;
  std::string path_, error_;
  uint64_t offset_ = 0;
  uint32_t data_crc_ = 0;  // of the data section so far (from the magic on)
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  // The open chunk: its records, time range and, per channel, (log time, offset in records).
  std::string chunk_;
  uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::map<uint16_t, uint32_t> sequence_;
  std::map<uint16_t, uint64_t> channel_counts_;
  uint64_t message_count_ = 0, start_ns_ = UINT64_MAX, end_ns_ = 0;
  bool closed_ = false;
};

}  // namespace egoexo::server
