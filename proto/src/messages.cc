#include "egoexo/proto/messages.h"

#include <cmath>
#include <functional>
#include <initializer_list>
#include <nlohmann/json.hpp>

namespace egoexo::proto {
namespace {

using nlohmann::json;

Error BadField(const std::string& message) { return Error{"bad_field", message}; }

// Field readers: each returns an error naming the field, or fills `out` (left alone if absent).
std::optional<Error> ReadNumber(const json& msg, const char* key, double lo, double hi,
                                double* out) {
  const auto it = msg.find(key);
  if (it == msg.end()) return std::nullopt;
  if (!it->is_number()) return BadField(std::string("'") + key + "' must be a number");
  const double v = it->get<double>();
  if (!std::isfinite(v) || v < lo || v > hi) {
    return BadField(std::string("'") + key + "' must be within [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "], got " + it->dump());
  }
  *out = v;
  return std::nullopt;
}

std::optional<Error> ReadInt(const json& msg, const char* key, int64_t lo, int64_t hi,
                             int64_t* out) {
  const auto it = msg.find(key);
  if (it == msg.end()) return std::nullopt;
  if (!it->is_number_integer() && !it->is_number_unsigned()) {
    return BadField(std::string("'") + key + "' must be an integer");
  }
  // Unsigned values above int64 range would wrap; compare as double first.
  if (it->get<double>() < static_cast<double>(lo) || it->get<double>() > static_cast<double>(hi)) {
    return BadField(std::string("'") + key + "' must be within [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "], got " + it->dump());
  }
  *out = it->get<int64_t>();
  return std::nullopt;
}

std::optional<Error> ReadString(const json& msg, const char* key, size_t max_bytes,
                                std::optional<std::string>* out) {
  const auto it = msg.find(key);
  if (it == msg.end()) return std::nullopt;
  if (!it->is_string()) return BadField(std::string("'") + key + "' must be a string");
  const auto& s = it->get_ref<const std::string&>();
  if (s.size() > max_bytes) {
    return BadField(std::string("'") + key + "' longer than " + std::to_string(max_bytes));
  }
  *out = s;
  return std::nullopt;
}

std::optional<Error> RejectUnknownKeys(const json& msg, std::initializer_list<const char*> keys) {
  for (const auto& [key, value] : msg.items()) {
    bool known = false;
    for (const char* k : keys) known = known || key == k;
    if (!known) {
      return BadField("unknown field '" + key.substr(0, 64) + "' in '" +
                      msg["type"].get<std::string>() + "'");
    }
  }
  return std::nullopt;
}

Expected<ClientMessage> ParseHello(const json& msg) {
  if (auto e = RejectUnknownKeys(msg, {"type", "role", "name", "token"})) return *e;
  Hello hello;
  std::optional<std::string> role, name;
  if (auto e = ReadString(msg, "role", 16, &role)) return *e;
  if (auto e = ReadString(msg, "name", 64, &name)) return *e;
  if (auto e = ReadString(msg, "token", 256, &hello.token)) return *e;
  if (role) {
    if (*role == "pilot")
      hello.role = Role::kPilot;
    else if (*role == "observer")
      hello.role = Role::kObserver;
    else if (*role == "trainer")
      hello.role = Role::kTrainer;
    else
      return BadField("'role' must be pilot, observer or trainer");
  }
  hello.name = name.value_or("");
  return ClientMessage{hello};
}

Expected<ClientMessage> ParseView(const json& msg, const ViewLimits& limits) {
  if (auto e = RejectUnknownKeys(
          msg, {"type",   "seq",   "mode",    "yaw",     "pitch",   "distance", "target",
                "fov",    "width", "height",  "quality", "max_fps", "f",        "back_s",
                "back_m", "auto",  "opacity", "session", "rov",     "points"})) {
    return *e;
  }
  View v;
  std::optional<std::string> mode;
  if (auto e = ReadString(msg, "mode", 16, &mode)) return *e;
  if (!mode) return BadField("'view' needs a 'mode'");
  if (*mode == "ego")
    v.mode = ViewMode::kEgo;
  else if (*mode == "eob")
    v.mode = ViewMode::kEob;
  else if (*mode == "orbit")
    v.mode = ViewMode::kOrbit;
  else if (*mode == "follow")
    v.mode = ViewMode::kFollow;
  else
    return BadField("'mode' must be ego, eob, orbit or follow");

  int64_t seq = 0, width = v.width, height = v.height, quality = v.quality, max_fps = v.max_fps;
  if (auto e = ReadInt(msg, "seq", 0, UINT32_MAX, &seq)) return *e;
  if (auto e = ReadNumber(msg, "yaw", -1e6, 1e6, &v.yaw_deg)) return *e;
  if (auto e = ReadNumber(msg, "pitch", -89.0, 89.0, &v.pitch_deg)) return *e;
  if (auto e = ReadNumber(msg, "distance", 0.2, 500.0, &v.distance_m)) return *e;
  if (auto e = ReadNumber(msg, "fov", 10.0, 120.0, &v.fov_deg)) return *e;
  if (auto e = ReadInt(msg, "width", 16, limits.max_width, &width)) return *e;
  if (auto e = ReadInt(msg, "height", 16, limits.max_height, &height)) return *e;
  if (auto e = ReadInt(msg, "quality", 1, 100, &quality)) return *e;
  if (auto e = ReadInt(msg, "max_fps", 1, limits.max_fps, &max_fps)) return *e;
  v.seq = static_cast<uint32_t>(seq);
  v.width = static_cast<int>(width);
  v.height = static_cast<int>(height);
  v.quality = static_cast<int>(quality);
  v.max_fps = static_cast<int>(max_fps);
  if (const auto it = msg.find("target"); it != msg.end() && !it->is_null()) {
    if (!it->is_array() || it->size() != 3) {
      return BadField("'target' must be null or an array of 3 numbers [x, y, z] in metres");
    }
    std::array<double, 3> t{};
    for (int i = 0; i < 3; ++i) {
      const json& c = (*it)[i];
      if (!c.is_number() || !std::isfinite(c.get<double>()) || std::abs(c.get<double>()) > 1e5) {
        return BadField("'target' must hold 3 finite numbers within ±100000 m");
      }
      t[i] = c.get<double>();
    }
    v.target_world = t;
  }
  if (const auto it = msg.find("rov"); it != msg.end()) {
    if (!it->is_boolean()) return BadField("'rov' must be true or false");
    v.show_rov = it->get<bool>();
  }
  if (const auto it = msg.find("points"); it != msg.end()) {
    if (!it->is_boolean()) return BadField("'points' must be true or false");
    v.show_points = it->get<bool>();
  }
  int64_t f = 0;
  if (msg.contains("f")) {
    if (auto e = ReadInt(msg, "f", 0, 10000, &f)) return *e;
    v.f = static_cast<int>(f);
  }
  double back = 0;
  if (msg.contains("back_s")) {
    if (auto e = ReadNumber(msg, "back_s", 0.0, 3600.0, &back)) return *e;
    v.back_s = back;
  }
  if (msg.contains("back_m")) {
    if (auto e = ReadNumber(msg, "back_m", 0.0, 10000.0, &back)) return *e;
    v.back_m = back;
  }
  if (const auto it = msg.find("auto"); it != msg.end()) {
    if (!it->is_boolean()) return BadField("'auto' must be true or false");
    v.back_auto = it->get<bool>();
  }
  if ((v.f.has_value() + v.back_s.has_value() + v.back_m.has_value() + v.back_auto) > 1) {
    return BadField("give at most one of 'f', 'back_s', 'back_m' and 'auto'");
  }
  if (auto e = ReadNumber(msg, "opacity", 0.1, 1.0, &v.opacity)) return *e;
  if (auto e = ReadString(msg, "session", 32, &v.follow_session)) return *e;
  return ClientMessage{v};
}

Expected<ClientMessage> ParsePlayback(const json& msg) {
  if (auto e = RejectUnknownKeys(msg, {"type", "action", "t", "speed", "label", "id"})) return *e;
  Playback p;
  std::optional<std::string> action;
  if (auto e = ReadString(msg, "action", 16, &action)) return *e;
  if (!action) return BadField("'playback' needs an 'action'");
  bool known = false;
  for (const auto a : {Playback::Action::kPlay, Playback::Action::kPause, Playback::Action::kSeek,
                       Playback::Action::kSpeed, Playback::Action::kBookmark,
                       Playback::Action::kUnbookmark, Playback::Action::kJump}) {
    if (*action == PlaybackActionName(a)) {
      p.action = a;
      known = true;
    }
  }
  if (!known)
    return BadField("'action' must be play, pause, seek, speed, bookmark, unbookmark or jump");
  if (auto e = ReadString(msg, "label", 64, &p.label)) return *e;
  if (msg.contains("id")) {
    int64_t id = 0;
    if (auto e = ReadInt(msg, "id", 1, 1000000000, &id)) return *e;
    p.id = static_cast<int>(id);
  }
  if (p.action == Playback::Action::kBookmark && !p.label)
    return BadField("'bookmark' needs a 'label'");
  if ((p.action == Playback::Action::kUnbookmark || p.action == Playback::Action::kJump) && !p.id)
    return BadField(std::string("'") + *action + "' needs the bookmark's 'id'");
  double v = 0;
  if (msg.contains("t")) {
    if (auto e = ReadNumber(msg, "t", 0.0, 1e7, &v)) return *e;
    p.t_s = v;
  }
  if (msg.contains("speed")) {
    if (auto e = ReadNumber(msg, "speed", 0.1, 16.0, &v)) return *e;
    p.speed = v;
  }
  if (p.action == Playback::Action::kSeek && !p.t_s) return BadField("'seek' needs 't'");
  if (p.action == Playback::Action::kSpeed && !p.speed) return BadField("'speed' needs 'speed'");
  return ClientMessage{p};
}

Expected<ClientMessage> ParsePing(const json& msg) {
  if (auto e = RejectUnknownKeys(msg, {"type", "t"})) return *e;
  Ping ping;
  double t = 0;
  if (msg.contains("t")) {
    if (auto e = ReadNumber(msg, "t", -1e300, 1e300, &t)) return *e;
    ping.t = t;
  }
  return ClientMessage{ping};
}

Expected<ClientMessage> ParseTelemetry(const json& msg) {
  if (auto e = RejectUnknownKeys(
          msg, {"type", "depth_m", "roll_deg", "pitch_deg", "yaw_deg", "altitude_m"}))
    return *e;
  Telemetry t;
  double v = 0;
  const std::pair<const char*, std::optional<double>*> angles[] = {
      {"roll_deg", &t.roll_deg}, {"pitch_deg", &t.pitch_deg}, {"yaw_deg", &t.yaw_deg}};
  for (const auto& [name, out] : angles) {
    if (!msg.contains(name)) continue;
    const double limit = std::string_view(name) == "yaw_deg" ? 360.0 : 180.0;
    if (auto e = ReadNumber(msg, name, -limit, limit, &v)) return *e;
    *out = v;
  }
  const int given = t.roll_deg.has_value() + t.pitch_deg.has_value() + t.yaw_deg.has_value();
  if (given != 0 && given != 3)
    return BadField("give 'roll_deg', 'pitch_deg' and 'yaw_deg' together");
  if (msg.contains("depth_m")) {
    if (auto e = ReadNumber(msg, "depth_m", -10.0, 11000.0, &v)) return *e;
    t.depth_m = v;
  }
  if (msg.contains("altitude_m")) {
    if (msg["altitude_m"].is_null()) {
      t.altitude_no_echo = true;
    } else {
      if (auto e = ReadNumber(msg, "altitude_m", 0.0, 1000.0, &v)) return *e;
      t.altitude_m = v;
    }
  }
  if (!t.depth_m && given == 0 && !t.altitude_m && !t.altitude_no_echo)
    return BadField("'telemetry' needs at least one of depth_m, the angles, altitude_m");
  return ClientMessage{t};
}

}  // namespace

const char* RoleName(Role role) {
  switch (role) {
    case Role::kPilot:
      return "pilot";
    case Role::kObserver:
      return "observer";
    case Role::kTrainer:
      return "trainer";
  }
  return "observer";
}

const char* ModeName(ViewMode mode) {
  switch (mode) {
    case ViewMode::kEgo:
      return "ego";
    case ViewMode::kEob:
      return "eob";
    case ViewMode::kOrbit:
      return "orbit";
    case ViewMode::kFollow:
      return "follow";
  }
  return "orbit";
}

const char* PlaybackActionName(Playback::Action action) {
  switch (action) {
    case Playback::Action::kPlay:
      return "play";
    case Playback::Action::kPause:
      return "pause";
    case Playback::Action::kSeek:
      return "seek";
    case Playback::Action::kSpeed:
      return "speed";
    case Playback::Action::kBookmark:
      return "bookmark";
    case Playback::Action::kUnbookmark:
      return "unbookmark";
    case Playback::Action::kJump:
      return "jump";
  }
  return "play";
}

Expected<ClientMessage> ParseClientMessage(std::string_view text, const ViewLimits& limits) {
  if (text.size() > kMaxTextMessageBytes) {
    return Error{"too_large", "message of " + std::to_string(text.size()) +
                                  " bytes exceeds the limit of " +
                                  std::to_string(kMaxTextMessageBytes)};
  }
  // Depth-limited parse: a callback rejects nesting deeper than 8, so a hostile "[[[[..." cannot
  // exhaust the stack.
  int depth_exceeded = 0;
  json::parser_callback_t depth_guard = [&](int depth, json::parse_event_t, json&) {
    if (depth > 8) depth_exceeded = 1;
    return depth <= 8;
  };
  json msg = json::parse(text.begin(), text.end(), depth_guard, /*allow_exceptions=*/false);
  if (depth_exceeded) return Error{"bad_json", "message nested deeper than 8 levels"};
  if (msg.is_discarded()) return Error{"bad_json", "message is not valid JSON"};
  if (!msg.is_object()) return Error{"bad_json", "message must be a JSON object"};
  const auto type = msg.find("type");
  if (type == msg.end() || !type->is_string()) {
    return Error{"bad_type", "message needs a string 'type'"};
  }
  const auto& t = type->get_ref<const std::string&>();
  if (t == "hello") return ParseHello(msg);
  if (t == "view") return ParseView(msg, limits);
  if (t == "ping") return ParsePing(msg);
  if (t == "playback") return ParsePlayback(msg);
  if (t == "telemetry") return ParseTelemetry(msg);
  if (t == "record") {
    if (auto e = RejectUnknownKeys(msg, {"type", "action"})) return *e;
    std::optional<std::string> action;
    if (auto e = ReadString(msg, "action", 16, &action)) return *e;
    if (!action || (*action != "start" && *action != "stop"))
      return BadField("'record' needs an 'action': start or stop");
    return ClientMessage{Record{*action == "start"}};
  }
  if (t == "push_view") {
    if (auto e = RejectUnknownKeys(msg, {"type", "lock", "release"})) return *e;
    PushView p;
    for (const auto& [key, slot] : {std::pair{"lock", &p.lock}, {"release", &p.release}}) {
      if (const auto it = msg.find(key); it != msg.end()) {
        if (!it->is_boolean()) return BadField(std::string("'") + key + "' must be true or false");
        *slot = it->get<bool>();
      }
    }
    if (p.lock && p.release) return BadField("'lock' and 'release' together");
    return ClientMessage{p};
  }
  return Error{"bad_type", "unknown message type '" + t.substr(0, 32) + "'"};
}

std::string SerializeWelcome(uint64_t session_id, Role role, const ViewLimits& limits,
                             bool takes_telemetry, bool can_record) {
  json j = {{"type", "welcome"},
            {"takes_telemetry", takes_telemetry},
            {"can_record", can_record},
            {"session", std::to_string(session_id)},
            {"role", RoleName(role)},
            {"roles", {"pilot", "observer", "trainer"}},
            {"modes", {"orbit", "ego", "eob"}},
            {"limits",
             {{"max_width", limits.max_width},
              {"max_height", limits.max_height},
              {"max_fps", limits.max_fps},
              {"max_cameras", limits.max_cameras},
              {"max_mbit_s", limits.max_mbit_s},
              {"max_message_bytes", kMaxTextMessageBytes}}}};
  return j.dump();
}

std::string SerializeError(const Error& error) {
  // dump() with replacement: a message quoting client bytes may hold invalid UTF-8.
  return json{{"type", "error"}, {"code", error.code}, {"message", error.message}}.dump(
      -1, ' ', false, json::error_handler_t::replace);
}

std::string SerializeClients(const std::vector<ClientInfo>& clients) {
  json list = json::array();
  for (const ClientInfo& c : clients) {
    json j = {{"session", std::to_string(c.session)}, {"name", c.name}, {"role", RoleName(c.role)}};
    if (c.mode) j["mode"] = ModeName(*c.mode);
    if (c.mode == ViewMode::kFollow) j["follows"] = c.follows;
    list.push_back(std::move(j));
  }
  return json{{"type", "clients"}, {"clients", list}}.dump(-1, ' ', false,
                                                           json::error_handler_t::replace);
}

std::string SerializePushedView(uint64_t from_session, const std::string& from_name, bool lock,
                                const View& v) {
  json view = {{"mode", ModeName(v.mode)},
               {"yaw", v.yaw_deg},
               {"pitch", v.pitch_deg},
               {"distance", v.distance_m},
               {"fov", v.fov_deg}};
  view["target"] = v.target_world ? json(*v.target_world) : json(nullptr);
  if (v.f) view["f"] = *v.f;
  if (v.back_s) view["back_s"] = *v.back_s;
  if (v.back_m) view["back_m"] = *v.back_m;
  if (v.back_auto) view["auto"] = true;
  return json{{"type", "pushed_view"},
              {"from", std::to_string(from_session)},
              {"name", from_name},
              {"lock", lock},
              {"view", view}}
      .dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string SerializeViewReleased(uint64_t from_session) {
  return json{{"type", "pushed_view"}, {"from", std::to_string(from_session)}, {"released", true}}
      .dump();
}

std::string SerializePong(std::optional<double> t, uint64_t server_time_ns) {
  json j = {{"type", "pong"}, {"server_time_ns", server_time_ns}};
  if (t) j["t"] = *t;
  return j.dump();
}

std::string SerializeScene(const SceneSummary& s) {
  json j = {{"type", "scene"},
            {"version", s.version},
            {"capture_time_ns", s.capture_time_ns},
            {"rov_pose",
             {{"position", s.rov_position_world},
              {"orientation_xyzw", s.rov_orientation_world},
              {"heading_deg", s.rov_heading_deg},
              {"compass_deg", s.rov_compass_deg},
              {"heading_reference", s.heading_reference},
              {"pitch_deg", s.rov_pitch_deg},
              {"roll_deg", s.rov_roll_deg}}},
            {"dive_s", s.dive_s},
            {"alarm",
             {{"active", s.alarm.active()},
              {"clearance", s.alarm.clearance},
              {"clearance_m", s.alarm.clearance_m},
              {"camera", s.alarm.camera}}},
            {"clients", s.clients},
            {"tracking_state", s.tracking_state}};
  if (!s.stats.empty()) {
    json stats = json::object();
    for (const auto& [name, value] : s.stats) stats[name] = value;
    j["stats"] = stats;
  }
  if (s.depth_m) j["depth_m"] = *s.depth_m;
  if (s.altitude_m) {
    j["altitude_m"] = *s.altitude_m;
    j["altitude_source"] = s.altitude_source;
  }
  if (s.slam) {
    j["slam"] = {{"state", s.slam->state},
                 {"map_id", s.slam->map_id},
                 {"keyframes", s.slam->keyframes},
                 {"map_points", s.slam->map_points},
                 {"tracked_points", s.slam->tracked_points},
                 {"track_ms", s.slam->track_ms}};
    j["map_points"] = s.slam->map_points;
  }
  if (s.ground) {
    // NaN (undefined: no plane yet, no previous plane) goes out as null.
    const auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    const auto& m = s.ground->metrics;
    const auto& u = s.ground->summary;
    j["ground"] = {{"keyframes", s.ground->keyframes},
                   {"tiles", s.ground->tiles},
                   {"triangles", s.ground->triangles},
                   {"memory_mb", s.ground->memory_mb},
                   {"metrics",
                    {{"success", m.success},
                     {"inlier_fraction", number(m.inlier_fraction)},
                     {"rmse", number(m.rmse)},
                     {"normal_drift_deg", number(m.normal_drift_deg)},
                     {"altitude", number(m.altitude)},
                     {"altitude_drift", number(m.altitude_drift)},
                     {"candidates", m.candidates},
                     {"ms", m.ms}}},
                   {"summary",
                    {{"success_rate", number(u.success_rate)},
                     {"inlier_fraction", number(u.inlier_fraction)},
                     {"rmse", number(u.rmse)},
                     {"normal_drift_deg", number(u.normal_drift_deg)},
                     {"altitude_drift", number(u.altitude_drift)},
                     {"median_ms", number(u.median_ms)}}}};
  }
  if (s.scale) {
    j["scale"] = {{"value", s.scale->value},           {"source", s.scale->source},
                  {"confidence", s.scale->confidence}, {"samples", s.scale->samples},
                  {"fixed", s.scale->fixed},           {"stale", s.scale->stale}};
  }
  if (!s.world_up_source.empty()) j["world_up_source"] = s.world_up_source;
  if (s.past_maps > 0) j["past_maps"] = s.past_maps;
  if (s.estimate_error) {
    const auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    j["estimate_error"] = {{"position_m", number(s.estimate_error->position_m)},
                           {"heading_deg", number(s.estimate_error->heading_deg)},
                           {"scale_percent", number(s.estimate_error->scale_percent)}};
  }
  if (s.recording) {
    j["recording"] = {{"state", s.recording->writing ? "writing" : "stopped"},
                      {"frames_written", s.recording->frames_written},
                      {"frames_lost", s.recording->frames_lost},
                      {"elapsed_s", s.recording->elapsed_s},
                      {"folder", s.recording->folder},
                      {"by", s.recording->by}};
    if (!s.recording->problem.empty()) j["recording"]["problem"] = s.recording->problem;
  }
  if (s.playback) {
    j["playback"] = {{"playing", s.playback->playing},
                     {"speed", s.playback->speed},
                     {"t_s", s.playback->t_s},
                     {"duration_s", s.playback->duration_s},
                     {"bookmarks_version", s.playback->bookmarks_version}};
    if (!s.playback->by.empty()) {
      j["playback"]["by"] = s.playback->by;
      j["playback"]["action"] = s.playback->action;
    }
  }
  return j.dump();
}

std::string WithPastPaths(const std::string& scene_json,
                          const std::vector<std::vector<std::array<double, 3>>>& paths) {
  if (scene_json.size() < 2) return scene_json;
  return scene_json.substr(0, scene_json.size() - 1) + ",\"past_paths\":" + json(paths).dump() +
         "}";
}

std::string WithBookmarks(const std::string& scene_json, const std::vector<Bookmark>& bookmarks) {
  if (scene_json.size() < 2) return scene_json;
  json list = json::array();
  for (const Bookmark& b : bookmarks)
    list.push_back({{"id", b.id}, {"t_s", b.t_s}, {"label", b.label}, {"by", b.by}});
  return scene_json.substr(0, scene_json.size() - 1) +
         ",\"bookmarks\":" + list.dump(-1, ' ', false, json::error_handler_t::replace) + "}";
}

std::string WithTrajectory(const std::string& scene_json, size_t start,
                           const std::vector<std::array<double, 3>>& points) {
  if (start >= points.size() || scene_json.size() < 2) return scene_json;
  json tail = json::array();
  for (size_t i = start; i < points.size(); ++i) tail.push_back(points[i]);
  const json trajectory = {{"start", start}, {"points", tail}};
  // Splice into the object: the shared part is serialised once per scene version.
  return scene_json.substr(0, scene_json.size() - 1) + ",\"trajectory\":" + trajectory.dump() + "}";
}

}  // namespace egoexo::proto
