// An MCAP file reader (issue 25), from the published specification (mcap.dev/spec, version 0),
// as a streaming reader works: the data section record by record from the magic on, so it needs
// no summary and a file cut off by a crash reads up to its last complete record. Chunks may be
// uncompressed only (Debian's build of this project links no zstd or lz4; a compressed chunk is an
// error that says how to convert the file).
//
// An MCAP is untrusted input: every length is checked against what is left of its record and of
// the file before anything is read or allocated; a chunk is at most kMaxMcapChunkBytes; the CRC-32
// of each chunk and of the data section are checked where the writer set them (0: not computed).
// Errors are values naming the file, the byte offset and the problem.
//
// Threading: one thread per reader (MessageAt keeps the last chunk it read).
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "egoexo/common/error.h"

namespace egoexo::server {

constexpr uint64_t kMaxMcapChunkBytes = uint64_t{256} << 20;

class McapReader {
 public:
  struct Schema {
    uint16_t id = 0;
    std::string name, encoding, data;
  };
  struct Channel {
    uint16_t id = 0, schema_id = 0;
    std::string topic, message_encoding;
  };
  // Where a message record is, to read it again: the file offset of its chunk record and its
  // offset within the chunk's records, or (outside a chunk) its own record's file offset.
  struct Location {
    bool in_chunk = false;
    uint64_t chunk_offset = 0;
    uint64_t offset = 0;
  };
  struct Message {
    uint16_t channel_id = 0;
    uint64_t log_time_ns = 0;
    std::string_view data;  // valid during the callback only
    Location where;
  };
  // How a scan ended.
  struct Scan {
    uint64_t messages = 0;
    bool complete = false;    // reached the data end record (a file cut off has none)
    std::string ended_early;  // why not, naming the byte offset ("" when complete)
  };

  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  // Opens `path` and reads its magic and header.
  static Expected<std::unique_ptr<McapReader>> Open(const std::string& path);

  // Every message of the data section in file order, after the schema and channel records before
  // it. An error for damage that is not a cut-off end: a failed CRC, a record that contradicts its
  // own lengths, a compressed chunk, a message on a channel never declared.
  Expected<Scan> ReadAll(const std::function<void(const Message&)>& on_message);
  // A message's data again, from where ReadAll found it.
  Expected<std::string> MessageAt(const Location& where);

  const std::map<uint16_t, Schema>& schemas() const { return schemas_; }
  const std::map<uint16_t, Channel>& channels() const { return channels_; }
  const std::string& library() const { return library_; }
  const std::string& path() const { return path_; }

 private:
  McapReader() = default;
  // `n` bytes at `offset` into `out`; false when the file ends first.
  bool ReadAt(uint64_t offset, uint64_t n, std::string* out);
  std::optional<Error> Records(std::string_view records, uint64_t base, bool in_chunk,
                               uint64_t chunk_offset,
                               const std::function<void(const Message&)>& on_message,
                               uint64_t* count);
  // A chunk's records (the chunk record's content at `offset`), CRC checked.
  Expected<std::string> ChunkRecords(uint64_t offset, std::string_view content);
  Error Damaged(uint64_t offset, const std::string& what) const;

  std::FILE* file_ = nullptr;
  std::string path_, library_;
  uint64_t size_ = 0;
  std::map<uint16_t, Schema> schemas_;
  std::map<uint16_t, Channel> channels_;
  uint64_t cached_chunk_ = UINT64_MAX;  // MessageAt's last chunk (file offset) and its records
  std::string cached_records_;
};

// RFC 4648 base64 back to bytes; nullopt for text that is not base64.
std::optional<std::string> FromBase64(std::string_view text);

}  // namespace egoexo::server
