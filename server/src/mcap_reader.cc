#include "mcap_reader.h"

#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>

#include "mcap_format.h"
#include "mcap_writer.h"  // Crc32

namespace egoexo::server {
namespace {

using namespace mcap;  // NOLINT: the format's constants

// Little-endian fields of one record's content, each checked against what is left.
class Cursor {
 public:
  explicit Cursor(std::string_view s) : s_(s) {}
  bool U16(uint16_t* v) { return Le(v); }
  bool U32(uint32_t* v) { return Le(v); }
  bool U64(uint64_t* v) { return Le(v); }
  bool Str(std::string* v) {  // uint32 length, then the bytes
    uint32_t n;
    if (!U32(&n) || n > s_.size() - at_) return false;
    v->assign(s_.substr(at_, n));
    at_ += n;
    return true;
  }
  bool Skip(uint64_t n) {
    if (n > s_.size() - at_) return false;
    at_ += n;
    return true;
  }
  std::string_view Rest() const { return s_.substr(at_); }

 private:
  template <typename T>
  bool Le(T* v) {
    if (sizeof(T) > s_.size() - at_) return false;
    T out = 0;
    for (size_t i = 0; i < sizeof(T); ++i)
      out |= static_cast<T>(static_cast<uint8_t>(s_[at_ + i])) << (8 * i);
    *v = out;
    at_ += sizeof(T);
    return true;
  }
  std::string_view s_;
  size_t at_ = 0;
};

// The record length after a record's opcode at `at` (8 bytes there must exist).
uint64_t RecordLength(std::string_view s, size_t at) {
  uint64_t v = 0;
  Cursor(s.substr(at + 1, 8)).U64(&v);
  return v;
}

}  // namespace

McapReader::~McapReader() {
  if (file_) std::fclose(file_);
}

Error McapReader::Damaged(uint64_t offset, const std::string& what) const {
  return Error{"bad_mcap", path_ + ": byte " + std::to_string(offset) + ": " + what};
}

bool McapReader::ReadAt(uint64_t offset, uint64_t n, std::string* out) {
  if (offset > size_ || n > size_ - offset) return false;
  out->resize(static_cast<size_t>(n));
  if (fseeko(file_, static_cast<off_t>(offset), SEEK_SET) != 0) return false;
  return n == 0 || std::fread(out->data(), 1, out->size(), file_) == out->size();
}

Expected<std::unique_ptr<McapReader>> McapReader::Open(const std::string& path) {
  std::unique_ptr<McapReader> r(new McapReader);
  r->path_ = path;
  struct stat st;
  if (::stat(path.c_str(), &st) != 0)
    return Error{"bad_mcap", "cannot open " + path + ": " + std::strerror(errno)};
  if (!S_ISREG(st.st_mode)) return Error{"bad_mcap", path + " is not a regular file"};
  r->size_ = static_cast<uint64_t>(st.st_size);
  r->file_ = std::fopen(path.c_str(), "rb");
  if (!r->file_) return Error{"bad_mcap", "cannot open " + path + ": " + std::strerror(errno)};
  std::string head;
  if (!r->ReadAt(0, kMagicSize, &head) || head != std::string(kMagic, kMagicSize))
    return Error{"bad_mcap", path + " is not an MCAP file (no MCAP magic at its start)"};
  std::string record;
  if (!r->ReadAt(kMagicSize, kRecordHead, &record) || record[0] != kHeader)
    return r->Damaged(kMagicSize, "no header record after the magic");
  const uint64_t length = RecordLength(record, 0);
  std::string content;
  if (length > (uint64_t{1} << 20) || !r->ReadAt(kMagicSize + kRecordHead, length, &content))
    return r->Damaged(kMagicSize, "the header record runs past the end of the file");
  Cursor c(content);
  std::string profile;
  if (!c.Str(&profile) || !c.Str(&r->library_))
    return r->Damaged(kMagicSize, "a malformed header record");
  return r;
}

Expected<std::string> McapReader::ChunkRecords(uint64_t offset, std::string_view content) {
  Cursor c(content);
  uint64_t start_ns, end_ns, uncompressed_size, records_size;
  uint32_t crc;
  std::string compression;
  if (!c.U64(&start_ns) || !c.U64(&end_ns) || !c.U64(&uncompressed_size) || !c.U32(&crc) ||
      !c.Str(&compression) || !c.U64(&records_size) || records_size != c.Rest().size())
    return Damaged(offset, "a malformed chunk record");
  if (!compression.empty())
    return Damaged(offset, "a chunk compressed with '" + compression +
                               "'; this server reads uncompressed MCAP only (convert the file "
                               "with `mcap compress --compression none IN -o OUT`, mcap CLI)");
  std::string records(c.Rest());
  if (records.size() != uncompressed_size)
    return Damaged(offset, "a chunk whose records are not its stated uncompressed size");
  if (crc != 0) {
    const uint32_t actual = Crc32(records.data(), records.size());
    if (actual != crc) {
      char text[160];
      std::snprintf(text, sizeof(text),
                    "a chunk fails its CRC-32 (stored %08x, computed %08x): the file is damaged",
                    crc, actual);
      return Damaged(offset, text);
    }
  }
  return records;
}

std::optional<Error> McapReader::Records(std::string_view records, uint64_t base, bool in_chunk,
                                         uint64_t chunk_offset,
                                         const std::function<void(const Message&)>& on_message,
                                         uint64_t* count) {
  uint64_t at = 0;
  while (at < records.size()) {
    const uint64_t where = base + at;
    if (records.size() - at < kRecordHead) return Damaged(where, "a record cut short in a chunk");
    const uint8_t op = static_cast<uint8_t>(records[at]);
    const uint64_t length = RecordLength(records, at);
    if (length > records.size() - at - kRecordHead)
      return Damaged(where, "a record runs past the end of its chunk");
    Cursor c(records.substr(at + kRecordHead, length));
    if (op == kSchema) {
      Schema s;
      if (!c.U16(&s.id) || !c.Str(&s.name) || !c.Str(&s.encoding) || !c.Str(&s.data))
        return Damaged(where, "a malformed schema record");
      schemas_[s.id] = std::move(s);
    } else if (op == kChannel) {
      Channel ch;
      uint32_t metadata_bytes;
      if (!c.U16(&ch.id) || !c.U16(&ch.schema_id) || !c.Str(&ch.topic) ||
          !c.Str(&ch.message_encoding) || !c.U32(&metadata_bytes) || !c.Skip(metadata_bytes))
        return Damaged(where, "a malformed channel record");
      channels_[ch.id] = std::move(ch);
    } else if (op == kMessage) {
      Message m;
      uint32_t sequence;
      uint64_t publish_ns;
      if (!c.U16(&m.channel_id) || !c.U32(&sequence) || !c.U64(&m.log_time_ns) ||
          !c.U64(&publish_ns))
        return Damaged(where, "a malformed message record");
      if (!channels_.count(m.channel_id))
        return Damaged(where, "a message on channel " + std::to_string(m.channel_id) +
                                  ", which no channel record declares");
      m.data = c.Rest();
      m.where = {in_chunk, chunk_offset, in_chunk ? at : where};
      on_message(m);
      ++*count;
    }
    // Other records inside a chunk (none are defined but the three above) are skipped.
    at += kRecordHead + length;
  }
  return std::nullopt;
}

Expected<McapReader::Scan> McapReader::ReadAll(
    const std::function<void(const Message&)>& on_message) {
  Scan scan;
  uint64_t at = kMagicSize;
  uint32_t data_crc = Crc32(kMagic, kMagicSize);
  std::string head, content;
  while (true) {
    if (!ReadAt(at, kRecordHead, &head)) {
      scan.ended_early = "the file ends at byte " + std::to_string(size_) +
                         " without a data end record (cut off?)";
      return scan;
    }
    const uint8_t op = static_cast<uint8_t>(head[0]);
    const uint64_t length = RecordLength(head, 0);
    if (op == kDataEnd || op == kFooter) {
      if (op == kDataEnd && length >= 4 && ReadAt(at + kRecordHead, 4, &content)) {
        uint32_t stored = 0;
        Cursor(content).U32(&stored);
        if (stored != 0 && stored != data_crc)
          return Damaged(at, "the data section fails its CRC-32: the file is damaged");
      }
      scan.complete = true;
      return scan;
    }
    if (length > size_ - at - kRecordHead) {
      scan.ended_early =
          "the record at byte " + std::to_string(at) + " runs past the end of the file (cut off?)";
      return scan;
    }
    const bool wanted = op == kSchema || op == kChannel || op == kMessage || op == kChunk;
    if (wanted) {
      if (op == kChunk && length > kMaxMcapChunkBytes)
        return Damaged(
            at, "a chunk of " + std::to_string(length >> 20) + " MiB; at most 256 MiB are read");
      if (length > kMaxMcapChunkBytes) return Damaged(at, "a record over 256 MiB");
      if (!ReadAt(at + kRecordHead, length, &content)) return Damaged(at, "cannot read the record");
      data_crc = Crc32(head.data(), head.size(), data_crc);
      data_crc = Crc32(content.data(), content.size(), data_crc);
      std::optional<Error> error;
      if (op == kChunk) {
        Expected<std::string> records = ChunkRecords(at, content);
        if (!records.ok()) return records.error();
        // The records start after the chunk's fixed fields: their offsets are named from there.
        const uint64_t records_at = at + kRecordHead + (length - records->size());
        error = Records(*records, records_at, true, at, on_message, &scan.messages);
      } else {
        std::string record = head + content;
        error = Records(record, at, false, 0, on_message, &scan.messages);
      }
      if (error) return *error;
    } else {
      // Message indexes, attachments, metadata: not needed by a linear read; still in the CRC.
      uint64_t left = length;
      data_crc = Crc32(head.data(), head.size(), data_crc);
      uint64_t from = at + kRecordHead;
      while (left > 0) {
        const uint64_t n = std::min<uint64_t>(left, 1 << 20);
        if (!ReadAt(from, n, &content)) return Damaged(at, "cannot read the record");
        data_crc = Crc32(content.data(), content.size(), data_crc);
        from += n;
        left -= n;
      }
    }
    at += kRecordHead + length;
  }
}

Expected<std::string> McapReader::MessageAt(const Location& where) {
  std::string_view records;
  std::string single;
  uint64_t at = where.offset;
  if (where.in_chunk) {
    if (cached_chunk_ != where.chunk_offset) {
      std::string head, content;
      if (!ReadAt(where.chunk_offset, kRecordHead, &head) || head[0] != kChunk)
        return Damaged(where.chunk_offset, "no chunk record here any more (the file changed?)");
      const uint64_t length = RecordLength(head, 0);
      if (length > kMaxMcapChunkBytes ||
          !ReadAt(where.chunk_offset + kRecordHead, length, &content))
        return Damaged(where.chunk_offset, "the chunk cannot be read again (the file changed?)");
      Expected<std::string> r = ChunkRecords(where.chunk_offset, content);
      if (!r.ok()) return r.error();
      cached_records_ = std::move(r).value();
      cached_chunk_ = where.chunk_offset;
    }
    records = cached_records_;
  } else {
    std::string head;
    if (!ReadAt(at, kRecordHead, &head)) return Damaged(at, "the message cannot be read again");
    const uint64_t length = RecordLength(head, 0);
    if (length > kMaxMcapChunkBytes || !ReadAt(at + kRecordHead, length, &single))
      return Damaged(at, "the message cannot be read again");
    single = head + single;
    records = single;
    at = 0;
  }
  if (at > records.size() || records.size() - at < kRecordHead ||
      static_cast<uint8_t>(records[at]) != kMessage)
    return Damaged(where.offset, "no message record here any more (the file changed?)");
  const uint64_t length = RecordLength(records, at);
  constexpr uint64_t kMessageFields = 2 + 4 + 8 + 8;
  if (length < kMessageFields || length > records.size() - at - kRecordHead)
    return Damaged(where.offset, "a malformed message record");
  return std::string(records.substr(at + kRecordHead + kMessageFields, length - kMessageFields));
}

std::optional<std::string> FromBase64(std::string_view text) {
  static const auto kValues = [] {
    std::array<int8_t, 256> v;
    v.fill(-1);
    const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for (int i = 0; i < 64; ++i) v[static_cast<uint8_t>(alphabet[i])] = static_cast<int8_t>(i);
    return v;
  }();
  if (text.size() % 4 != 0) return std::nullopt;
  std::string out;
  out.reserve(text.size() / 4 * 3);
  for (size_t i = 0; i < text.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const char ch = text[i + k];
      if (ch == '=' && i + 4 == text.size() && k >= 2) {
        v[k] = 0;
        ++pad;
        continue;
      }
      if (pad > 0) return std::nullopt;  // data after padding
      v[k] = kValues[static_cast<uint8_t>(ch)];
      if (v[k] < 0) return std::nullopt;
    }
    const uint32_t bits = (v[0] << 18) | (v[1] << 12) | (v[2] << 6) | v[3];
    out.push_back(static_cast<char>(bits >> 16));
    if (pad < 2) out.push_back(static_cast<char>((bits >> 8) & 0xFF));
    if (pad < 1) out.push_back(static_cast<char>(bits & 0xFF));
  }
  return out;
}

}  // namespace egoexo::server
