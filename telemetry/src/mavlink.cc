#include "egoexo/telemetry/mavlink.h"

#include <cstring>
#include <sstream>

namespace egoexo::telemetry {
namespace {

constexpr uint8_t kStartV1 = 0xFE;
constexpr uint8_t kStartV2 = 0xFD;
constexpr uint8_t kIncompatSigned = 0x01;
constexpr size_t kSignatureBytes = 13;

// Little-endian field access into a zero-extended payload (MAVLink is little-endian on the wire).
template <typename T>
T Get(const std::vector<uint8_t>& p, size_t offset) {
  T value{};
  if (offset + sizeof(T) <= p.size()) std::memcpy(&value, p.data() + offset, sizeof(T));
  return value;
}
template <typename T>
void Put(std::vector<uint8_t>* p, size_t offset, T value) {
  std::memcpy(p->data() + offset, &value, sizeof(T));
}

}  // namespace

std::optional<MavlinkMessageInfo> MessageInfo(uint32_t msgid) {
  // CRC_EXTRA and the full payload length (base fields plus extensions), from common.xml and
  // ardupilotmega.xml.
  switch (msgid) {
    case kHeartbeat:
      return MavlinkMessageInfo{50, 9, "HEARTBEAT"};
    case kSystemTime:
      return MavlinkMessageInfo{137, 12, "SYSTEM_TIME"};
    case kScaledPressure:
      return MavlinkMessageInfo{115, 16, "SCALED_PRESSURE"};
    case kAttitude:
      return MavlinkMessageInfo{39, 28, "ATTITUDE"};
    case kGlobalPositionInt:
      return MavlinkMessageInfo{104, 28, "GLOBAL_POSITION_INT"};
    case kVfrHud:
      return MavlinkMessageInfo{20, 20, "VFR_HUD"};
    case kDistanceSensor:
      return MavlinkMessageInfo{85, 39, "DISTANCE_SENSOR"};
    case kScaledPressure2:
      return MavlinkMessageInfo{195, 16, "SCALED_PRESSURE2"};
    case kScaledPressure3:
      return MavlinkMessageInfo{131, 16, "SCALED_PRESSURE3"};
    case kRangefinder:
      return MavlinkMessageInfo{83, 8, "RANGEFINDER"};
    case kAhrs2:
      return MavlinkMessageInfo{47, 24, "AHRS2"};
    default:
      return std::nullopt;
  }
}

uint16_t CrcAccumulate(uint16_t crc, const uint8_t* data, size_t size) {
  for (size_t i = 0; i < size; ++i) {
    uint8_t tmp = data[i] ^ static_cast<uint8_t>(crc & 0xFF);
    tmp ^= static_cast<uint8_t>(tmp << 4);
    crc = static_cast<uint16_t>((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4));
  }
  return crc;
}

std::optional<MavlinkMessage> Decode(const MavlinkFrame& f) {
  const auto& p = f.payload;
  switch (f.msgid) {
    case kHeartbeat:
      return Heartbeat{Get<uint32_t>(p, 0), Get<uint8_t>(p, 4), Get<uint8_t>(p, 5),
                       Get<uint8_t>(p, 6), Get<uint8_t>(p, 7)};
    case kSystemTime:
      return SystemTime{Get<uint64_t>(p, 0), Get<uint32_t>(p, 8)};
    case kAttitude:
      return Attitude{Get<uint32_t>(p, 0), Get<float>(p, 4), Get<float>(p, 8), Get<float>(p, 12)};
    case kScaledPressure:
    case kScaledPressure2:
    case kScaledPressure3: {
      const int index = f.msgid == kScaledPressure ? 1 : f.msgid == kScaledPressure2 ? 2 : 3;
      return ScaledPressure{index, Get<uint32_t>(p, 0), Get<float>(p, 4), Get<int16_t>(p, 12)};
    }
    case kGlobalPositionInt:
      return GlobalPositionInt{Get<uint32_t>(p, 0), Get<int32_t>(p, 16), Get<uint16_t>(p, 26)};
    case kVfrHud:
      return VfrHud{Get<float>(p, 8), Get<int16_t>(p, 16)};
    case kDistanceSensor:
      return DistanceSensor{Get<uint32_t>(p, 0), Get<uint16_t>(p, 4), Get<uint16_t>(p, 6),
                            Get<uint16_t>(p, 8), Get<uint8_t>(p, 12)};
    case kRangefinder:
      return Rangefinder{Get<float>(p, 0)};
    case kAhrs2:
      return Ahrs2{Get<float>(p, 0), Get<float>(p, 4), Get<float>(p, 8), Get<float>(p, 12)};
    default:
      return std::nullopt;
  }
}

std::string MavlinkStats::Describe() const {
  std::ostringstream s;
  s << frames << " frames";
  const std::pair<const char*, uint64_t> dropped[] = {{"CRC failures", crc_failed},
                                                      {"truncated", truncated},
                                                      {"too long", too_long},
                                                      {"unknown messages", unknown_id},
                                                      {"from other systems", other_system},
                                                      {"garbage bytes", garbage_bytes}};
  for (const auto& [what, n] : dropped)
    if (n) s << ", " << n << " " << what;
  for (const auto& [id, n] : crc_failed_by_id) {
    const auto info = MessageInfo(id);
    s << " (" << n << " " << (info ? info->name : "?") << ")";
  }
  return s.str();
}

MavlinkParser::Step MavlinkParser::TryFrame(size_t at, bool final, MavlinkFrame* frame,
                                            size_t* consumed) {
  const uint8_t* b = buffer_.data() + at;
  const size_t left = buffer_.size() - at;
  const bool v2 = b[0] == kStartV2;
  const size_t header = v2 ? 10 : 6;
  if (left < 2 || left < header) {
    if (!final) return Step::kNeedMore;
    ++stats_.truncated;
    *consumed = left;
    return Step::kSkip;
  }
  const size_t len = b[1];
  const uint8_t incompat = v2 ? b[2] : 0;
  if (incompat & ~kIncompatSigned) {  // a flag this version of MAVLink 2 does not define
    ++stats_.garbage_bytes;
    *consumed = 1;
    return Step::kSkip;
  }
  const size_t total = header + len + 2 + ((incompat & kIncompatSigned) ? kSignatureBytes : 0);
  if (left < total) {
    if (!final) return Step::kNeedMore;
    ++stats_.truncated;
    *consumed = left;
    return Step::kSkip;
  }
  const uint32_t msgid = v2 ? (b[7] | (b[8] << 8) | (static_cast<uint32_t>(b[9]) << 16)) : b[5];
  const auto info = MessageInfo(msgid);
  if (!info) {
    // Without its CRC_EXTRA the frame cannot be checked: skip it whole, by its length.
    ++stats_.unknown_id;
    *consumed = total;
    return Step::kSkip;
  }
  uint16_t crc = CrcAccumulate(0xFFFF, b + 1, header - 1 + len);
  crc = CrcAccumulate(crc, &info->crc_extra, 1);
  const uint16_t wire = static_cast<uint16_t>(b[header + len] | (b[header + len + 1] << 8));
  if (crc != wire) {
    // Corrupt, or a start byte inside other data: look again from the next byte.
    ++stats_.crc_failed;
    ++stats_.crc_failed_by_id[msgid];
    *consumed = 1;
    return Step::kSkip;
  }
  *consumed = total;
  if (len > info->length) {
    ++stats_.too_long;
    return Step::kSkip;
  }
  const uint8_t sysid = v2 ? b[5] : b[3];
  if (sysid_ != 0 && sysid != sysid_) {
    ++stats_.other_system;
    return Step::kSkip;
  }
  if (incompat & kIncompatSigned) ++stats_.signed_frames;
  frame->version = v2 ? 2 : 1;
  frame->seq = v2 ? b[4] : b[2];
  frame->sysid = sysid;
  frame->compid = v2 ? b[6] : b[4];
  frame->msgid = msgid;
  frame->payload.assign(info->length, 0);  // zero-extended: MAVLink 2 truncates trailing zeros
  std::memcpy(frame->payload.data(), b + header, len);
  ++stats_.frames;
  ++stats_.by_id[msgid];
  return Step::kFrame;
}

std::vector<MavlinkFrame> MavlinkParser::Drain(bool final) {
  std::vector<MavlinkFrame> frames;
  size_t at = 0;
  while (at < buffer_.size()) {
    if (buffer_[at] != kStartV1 && buffer_[at] != kStartV2) {
      ++stats_.garbage_bytes;
      ++at;
      continue;
    }
    MavlinkFrame frame;
    size_t consumed = 0;
    const Step step = TryFrame(at, final, &frame, &consumed);
    if (step == Step::kNeedMore) break;
    at += consumed;
    if (step == Step::kFrame) frames.push_back(std::move(frame));
  }
  buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(at));
  return frames;
}

std::vector<MavlinkFrame> MavlinkParser::Feed(const uint8_t* data, size_t size) {
  buffer_.insert(buffer_.end(), data, data + size);
  return Drain(false);
}

std::vector<MavlinkFrame> MavlinkParser::FeedDatagram(const uint8_t* data, size_t size) {
  buffer_.assign(data, data + size);
  auto frames = Drain(true);
  buffer_.clear();
  return frames;
}

std::optional<MavlinkFrame> MavlinkParser::FeedRecord(const uint8_t* data, size_t size) {
  buffer_.assign(data, data + size);
  std::optional<MavlinkFrame> out;
  if (!buffer_.empty() && (buffer_[0] == kStartV1 || buffer_[0] == kStartV2)) {
    MavlinkFrame frame;
    size_t consumed = 0;
    if (TryFrame(0, /*final=*/true, &frame, &consumed) == Step::kFrame) out = std::move(frame);
  } else {
    stats_.garbage_bytes += size;
  }
  buffer_.clear();
  return out;
}

std::vector<uint8_t> EncodeFrame(uint32_t msgid, const std::vector<uint8_t>& payload, uint8_t sysid,
                                 uint8_t compid, uint8_t seq, int version) {
  const auto info = MessageInfo(msgid);
  size_t len = payload.size();
  std::vector<uint8_t> out;
  if (version == 1) {
    out = {kStartV1, static_cast<uint8_t>(len), seq, sysid, compid, static_cast<uint8_t>(msgid)};
  } else {
    // MAVLink 2 drops trailing zeros (keeping at least one byte).
    while (len > 1 && payload[len - 1] == 0) --len;
    out = {kStartV2,
           static_cast<uint8_t>(len),
           0,
           0,
           seq,
           sysid,
           compid,
           static_cast<uint8_t>(msgid & 0xFF),
           static_cast<uint8_t>((msgid >> 8) & 0xFF),
           static_cast<uint8_t>((msgid >> 16) & 0xFF)};
  }
  out.insert(out.end(), payload.begin(), payload.begin() + static_cast<std::ptrdiff_t>(len));
  uint16_t crc = CrcAccumulate(0xFFFF, out.data() + 1, out.size() - 1);
  const uint8_t extra = info ? info->crc_extra : 0;
  crc = CrcAccumulate(crc, &extra, 1);
  out.push_back(static_cast<uint8_t>(crc & 0xFF));
  out.push_back(static_cast<uint8_t>(crc >> 8));
  return out;
}

std::vector<uint8_t> Payload(const Attitude& m) {
  std::vector<uint8_t> p(28, 0);
  Put(&p, 0, m.time_boot_ms);
  Put(&p, 4, m.roll_rad);
  Put(&p, 8, m.pitch_rad);
  Put(&p, 12, m.yaw_rad);
  return p;
}

std::vector<uint8_t> Payload(const ScaledPressure& m) {
  std::vector<uint8_t> p(16, 0);
  Put(&p, 0, m.time_boot_ms);
  Put(&p, 4, m.press_abs_hpa);
  Put(&p, 12, m.temperature_cdeg);
  return p;
}

std::vector<uint8_t> Payload(const GlobalPositionInt& m) {
  std::vector<uint8_t> p(28, 0);
  Put(&p, 0, m.time_boot_ms);
  Put(&p, 16, m.relative_alt_mm);
  Put(&p, 26, m.hdg_cdeg);
  return p;
}

std::vector<uint8_t> Payload(const VfrHud& m) {
  std::vector<uint8_t> p(20, 0);
  Put(&p, 8, m.alt_m);
  Put(&p, 16, m.heading_deg);
  return p;
}

std::vector<uint8_t> Payload(const DistanceSensor& m) {
  std::vector<uint8_t> p(39, 0);
  Put(&p, 0, m.time_boot_ms);
  Put(&p, 4, m.min_distance_cm);
  Put(&p, 6, m.max_distance_cm);
  Put(&p, 8, m.current_distance_cm);
  Put(&p, 10, static_cast<uint8_t>(1));  // type: MAV_DISTANCE_SENSOR_ULTRASOUND (a sonar)
  Put(&p, 12, m.orientation);
  return p;
}

std::vector<uint8_t> Payload(const Heartbeat& m) {
  std::vector<uint8_t> p(9, 0);
  Put(&p, 0, m.custom_mode);
  Put(&p, 4, m.type);
  Put(&p, 5, m.autopilot);
  Put(&p, 6, m.base_mode);
  Put(&p, 7, m.system_status);
  Put(&p, 8, static_cast<uint8_t>(3));  // mavlink_version
  return p;
}

std::vector<uint8_t> Payload(const SystemTime& m) {
  std::vector<uint8_t> p(12, 0);
  Put(&p, 0, m.time_unix_us);
  Put(&p, 8, m.time_boot_ms);
  return p;
}

}  // namespace egoexo::telemetry
