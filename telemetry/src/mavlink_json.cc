#include "egoexo/telemetry/mavlink_json.h"

#include <cmath>
#include <nlohmann/json.hpp>

namespace egoexo::telemetry {
namespace {

using json = nlohmann::json;
constexpr size_t kMaxTextBytes = 64 * 1024;

// A finite number field, or nothing.
std::optional<double> Number(const json& m, const char* name) {
  const auto it = m.find(name);
  if (it == m.end() || !it->is_number()) return std::nullopt;
  const double v = it->get<double>();
  return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
}

std::optional<MavlinkMessage> Fail(std::string* why, const char* code) {
  if (why) *why = code;
  return std::nullopt;
}

}  // namespace

std::optional<MavlinkMessage> FromMavlink2Rest(std::string_view text, uint8_t sysid,
                                               std::string* why) {
  if (text.size() > kMaxTextBytes) return Fail(why, "bad_json");
  int too_deep = 0;
  json::parser_callback_t guard = [&](int depth, json::parse_event_t, json&) {
    if (depth > 8) too_deep = 1;
    return depth <= 8;
  };
  const json j = json::parse(text.begin(), text.end(), guard, /*allow_exceptions=*/false);
  if (too_deep || j.is_discarded() || !j.is_object()) return Fail(why, "bad_json");
  const auto header = j.find("header");
  const auto message = j.find("message");
  if (header == j.end() || !header->is_object() || message == j.end() || !message->is_object())
    return Fail(why, "bad_json");
  const auto system = Number(*header, "system_id");
  if (!system) return Fail(why, "bad_field");
  if (sysid != 0 && *system != sysid) return Fail(why, "other_system");
  const auto type = message->find("type");
  if (type == message->end() || !type->is_string()) return Fail(why, "bad_field");
  const std::string& name = type->get_ref<const std::string&>();
  const json& m = *message;
  if (name == "ATTITUDE") {
    const auto roll = Number(m, "roll"), pitch = Number(m, "pitch"), yaw = Number(m, "yaw");
    if (!roll || !pitch || !yaw) return Fail(why, "bad_field");
    Attitude a;
    a.roll_rad = static_cast<float>(*roll);
    a.pitch_rad = static_cast<float>(*pitch);
    a.yaw_rad = static_cast<float>(*yaw);
    return a;
  }
  if (name == "GLOBAL_POSITION_INT") {
    const auto alt = Number(m, "relative_alt");
    if (!alt || std::abs(*alt) > 2e9) return Fail(why, "bad_field");
    GlobalPositionInt g;
    g.relative_alt_mm = static_cast<int32_t>(*alt);
    return g;
  }
  if (name == "VFR_HUD") {
    const auto alt = Number(m, "alt");
    if (!alt) return Fail(why, "bad_field");
    VfrHud v;
    v.alt_m = static_cast<float>(*alt);
    return v;
  }
  if (name == "SCALED_PRESSURE2") {
    const auto p = Number(m, "press_abs");
    if (!p) return Fail(why, "bad_field");
    ScaledPressure s;
    s.index = 2;
    s.press_abs_hpa = static_cast<float>(*p);
    return s;
  }
  if (name == "DISTANCE_SENSOR") {
    const auto current = Number(m, "current_distance"), lo = Number(m, "min_distance"),
               hi = Number(m, "max_distance");
    const auto orientation = m.find("orientation");
    if (!current || !lo || !hi || orientation == m.end() || !orientation->is_object())
      return Fail(why, "bad_field");
    const auto o = orientation->find("type");
    if (o == orientation->end() || !o->is_string()) return Fail(why, "bad_field");
    const auto in_u16 = [](double v) { return v >= 0 && v <= 65535; };
    if (!in_u16(*current) || !in_u16(*lo) || !in_u16(*hi)) return Fail(why, "bad_field");
    DistanceSensor d;
    d.current_distance_cm = static_cast<uint16_t>(*current);
    d.min_distance_cm = static_cast<uint16_t>(*lo);
    d.max_distance_cm = static_cast<uint16_t>(*hi);
    // Only a downward sensor is an altimeter (MAV_SENSOR_ROTATION_PITCH_270 = 25).
    d.orientation = o->get_ref<const std::string&>() == "MAV_SENSOR_ROTATION_PITCH_270" ? 25 : 0;
    return d;
  }
  if (name == "RANGEFINDER") {
    const auto distance = Number(m, "distance");
    if (!distance) return Fail(why, "bad_field");
    Rangefinder r;
    r.distance_m = static_cast<float>(*distance);
    return r;
  }
  return Fail(why, "unused");
}

}  // namespace egoexo::telemetry
