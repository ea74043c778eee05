#include "mcap_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>

#include "mcap_format.h"

namespace egoexo::server {
namespace {

using namespace mcap;  // NOLINT: the format's constants

// Little-endian serialisation of the spec's field types.
class Bytes {
 public:
  Bytes& U8(uint8_t v) { return Raw(&v, 1); }
  Bytes& U16(uint16_t v) { return Le(v); }
  Bytes& U32(uint32_t v) { return Le(v); }
  Bytes& U64(uint64_t v) { return Le(v); }
  Bytes& Str(const std::string& s) {  // uint32 length, then the bytes
    U32(static_cast<uint32_t>(s.size()));
    return Raw(s.data(), s.size());
  }
  Bytes& Raw(const void* p, size_t n) {
    s_.append(static_cast<const char*>(p), n);
    return *this;
  }
  const std::string& str() const { return s_; }
  size_t size() const { return s_.size(); }

 private:
  template <typename T>
  Bytes& Le(T v) {
    for (size_t i = 0; i < sizeof(T); ++i) s_.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
    return *this;
  }
  std::string s_;
};

// A record: opcode, uint64 length, content.
std::string Record(uint8_t op, const Bytes& content) {
  Bytes r;
  r.U8(op).U64(content.size()).Raw(content.str().data(), content.size());
  return r.str();
}

std::string SchemaRecord(uint16_t id, const std::string& name, const std::string& encoding,
                         const std::string& data) {
  Bytes b;
  b.U16(id).Str(name).Str(encoding).Str(data);  // data: uint32 length prefix, like a string
  return Record(kSchema, b);
}

std::string ChannelRecord(uint16_t id, uint16_t schema_id, const std::string& topic,
                          const std::string& encoding,
                          const std::map<std::string, std::string>& metadata) {
  Bytes entries;
  for (const auto& [k, v] : metadata) entries.Str(k).Str(v);
  Bytes b;
  b.U16(id).U16(schema_id).Str(topic).Str(encoding);
  b.U32(static_cast<uint32_t>(entries.size())).Raw(entries.str().data(), entries.size());
  return Record(kChannel, b);
}

const std::array<uint32_t, 256>& CrcTable() {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  return table;
}

}  // namespace

uint32_t Crc32(const void* data, size_t size, uint32_t crc) {
  const auto& table = CrcTable();
  const auto* p = static_cast<const uint8_t*>(data);
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

McapWriter::~McapWriter() {
  if (file_) std::fclose(file_);
}

bool McapWriter::Fail(const std::string& what) {
  if (error_.empty()) error_ = what;
  return false;
}

bool McapWriter::Open(const std::string& path) {
  path_ = path;
  // O_EXCL: an existing file is never overwritten.
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return Fail("cannot create " + path + ": " + std::strerror(errno));
  file_ = ::fdopen(fd, "wb");
  if (!file_) {
    ::close(fd);
    return Fail("cannot open " + path + ": " + std::strerror(errno));
  }
  Bytes header;
  header.Str(options_.profile).Str("egoexo");
  return Emit(std::string(kMagic, kMagicSize)) && Emit(Record(kHeader, header));
}

bool McapWriter::Emit(const std::string& bytes) {
  if (!error_.empty()) return false;
  if (!file_) return Fail("the MCAP writer is not open");
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size())
    return Fail("cannot write " + path_ + ": " + std::strerror(errno));
  data_crc_ = Crc32(bytes.data(), bytes.size(), data_crc_);
  offset_ += bytes.size();
  return true;
}

uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                               const std::string& data) {
  const auto id = static_cast<uint16_t>(schemas_.size() + 1);
  schemas_.push_back({id, name, encoding, data});
  chunk_ += SchemaRecord(id, name, encoding, data);  // where a streaming reader meets it first
  return id;
}

uint16_t McapWriter::AddChannel(uint16_t schema_id, const std::string& topic,
                                const std::string& message_encoding,
                                const std::map<std::string, std::string>& metadata) {
  const auto id = static_cast<uint16_t>(channels_.size() + 1);
  channels_.push_back({id, schema_id, topic, message_encoding, metadata});
  chunk_ += ChannelRecord(id, schema_id, topic, message_encoding, metadata);
  return id;
}

bool McapWriter::Write(uint16_t channel_id, uint64_t log_time_ns, uint64_t publish_time_ns,
                       const std::string& data) {
  if (!error_.empty()) return false;
  if (channel_id == 0 || channel_id > channels_.size())
    return Fail("MCAP message on unknown channel " + std::to_string(channel_id));
  if (chunk_index_.empty()) chunk_start_ns_ = chunk_end_ns_ = log_time_ns;
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  chunk_index_[channel_id].push_back({log_time_ns, chunk_.size()});
  Bytes m;
  m.U16(channel_id).U32(sequence_[channel_id]++).U64(log_time_ns).U64(publish_time_ns);
  m.Raw(data.data(), data.size());
  chunk_ += Record(kMessage, m);
  ++channel_counts_[channel_id];
  ++message_count_;
  start_ns_ = std::min(start_ns_, log_time_ns);
  end_ns_ = std::max(end_ns_, log_time_ns);
  return chunk_.size() < options_.chunk_bytes || FlushChunk();
}

bool McapWriter::FlushChunk() {
  if (chunk_.empty()) return error_.empty();
  ChunkIndex index;
  index.start_ns = chunk_index_.empty() ? 0 : chunk_start_ns_;
  index.end_ns = chunk_index_.empty() ? 0 : chunk_end_ns_;
  index.chunk_offset = offset_;
  index.records_size = chunk_.size();
  Bytes c;
  c.U64(index.start_ns).U64(index.end_ns).U64(chunk_.size());
  c.U32(Crc32(chunk_.data(), chunk_.size())).Str("");  // uncompressed
  c.U64(chunk_.size()).Raw(chunk_.data(), chunk_.size());
  const std::string chunk_record = Record(kChunk, c);
  index.chunk_length = chunk_record.size();
  if (!Emit(chunk_record)) return false;
  // One message index per channel in the chunk, its entries in log-time order.
  const uint64_t indexes_start = offset_;
  for (auto& [channel, entries] : chunk_index_) {
    std::stable_sort(entries.begin(), entries.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    Bytes tuples;
    for (const auto& [t, at] : entries) tuples.U64(t).U64(at);
    Bytes mi;
    mi.U16(channel)
        .U32(static_cast<uint32_t>(tuples.size()))
        .Raw(tuples.str().data(), tuples.size());
    index.index_offsets[channel] = offset_;
    if (!Emit(Record(kMessageIndex, mi))) return false;
  }
  index.index_length = offset_ - indexes_start;
  chunk_indexes_.push_back(std::move(index));
  chunk_.clear();
  chunk_index_.clear();
  return true;
}

bool McapWriter::Close() {
  if (closed_) return error_.empty();
  closed_ = true;
  if (!FlushChunk()) return false;
  Bytes data_end;
  data_end.U32(data_crc_);  // of everything before this record
  if (!Emit(Record(kDataEnd, data_end))) return false;

  // The summary: groups of records, each located by a summary offset record.
  const uint64_t summary_start = offset_;
  uint32_t summary_crc = 0;
  std::vector<std::pair<uint8_t, std::pair<uint64_t, uint64_t>>> groups;  // op, (start, length)
  auto group = [&](uint8_t op, const std::string& records) {
    if (records.empty()) return true;
    groups.push_back({op, {offset_, records.size()}});
    summary_crc = Crc32(records.data(), records.size(), summary_crc);
    return Emit(records);
  };
  std::string schemas, channels, chunk_indexes;
  for (const Schema& s : schemas_) schemas += SchemaRecord(s.id, s.name, s.encoding, s.data);
  for (const Channel& c : channels_)
    channels += ChannelRecord(c.id, c.schema_id, c.topic, c.message_encoding, c.metadata);
  Bytes counts;
  for (const auto& [channel, n] : channel_counts_) counts.U16(channel).U64(n);
  Bytes stats;
  stats.U64(message_count_).U16(static_cast<uint16_t>(schemas_.size()));
  stats.U32(static_cast<uint32_t>(channels_.size())).U32(0).U32(0);  // attachments, metadata
  stats.U32(static_cast<uint32_t>(chunk_indexes_.size()));
  stats.U64(message_count_ ? start_ns_ : 0).U64(end_ns_);
  stats.U32(static_cast<uint32_t>(counts.size())).Raw(counts.str().data(), counts.size());
  for (const ChunkIndex& ci : chunk_indexes_) {
    Bytes offsets;
    for (const auto& [channel, at] : ci.index_offsets) offsets.U16(channel).U64(at);
    Bytes b;
    b.U64(ci.start_ns).U64(ci.end_ns).U64(ci.chunk_offset).U64(ci.chunk_length);
    b.U32(static_cast<uint32_t>(offsets.size())).Raw(offsets.str().data(), offsets.size());
    b.U64(ci.index_length).Str("").U64(ci.records_size).U64(ci.records_size);
    chunk_indexes += Record(kChunkIndex, b);
  }
  if (!group(kSchema, schemas) || !group(kChannel, channels) ||
      !group(kStatistics, Record(kStatistics, stats)) || !group(kChunkIndex, chunk_indexes))
    return false;
  const uint64_t summary_offset_start = offset_;
  std::string offsets;
  for (const auto& [op, where] : groups) {
    Bytes b;
    b.U8(op).U64(where.first).U64(where.second);
    offsets += Record(kSummaryOffset, b);
  }
  summary_crc = Crc32(offsets.data(), offsets.size(), summary_crc);
  if (!Emit(offsets)) return false;
  // The footer's CRC covers the summary through the footer's own fields before it.
  Bytes footer_head;
  footer_head.U8(kFooter).U64(8 + 8 + 4).U64(summary_start).U64(summary_offset_start);
  summary_crc = Crc32(footer_head.str().data(), footer_head.size(), summary_crc);
  Bytes footer = footer_head;
  footer.U32(summary_crc);
  if (!Emit(footer.str()) || !Emit(std::string(kMagic, kMagicSize))) return false;
  const bool flushed = std::fflush(file_) == 0 && ::fsync(::fileno(file_)) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!flushed || !closed) return Fail("cannot write " + path_ + ": " + std::strerror(errno));
  return true;
}

}  // namespace egoexo::server
