#include "mcap_recording.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "egoexo/common/error.h"
#include "egoexo/renderer/jpeg.h"
#include "mcap_export.h"

namespace egoexo::server {
namespace {

using nlohmann::json;

// What a channel is to the replay, from its schema name (and, for scene updates, its topic).
enum class Role {
  kSkip,     // not read: named in the notes
  kDerived,  // ours, derived from what is read (the vehicle's pose and path, the tracking state)
  kImage,
  kCalibration,
  kTransform,   // foxglove.FrameTransform
  kTransforms,  // foxglove.FrameTransforms: {"transforms": [...]}
  kFrame,
  kTiles,
  kTexture,
  kMetrics,
};

Role RoleOf(const std::string& schema, const std::string& topic) {
  static const std::map<std::string, Role> kRoles = {
      {"foxglove.CompressedImage", Role::kImage},
      {"foxglove.CameraCalibration", Role::kCalibration},
      {"foxglove.FrameTransform", Role::kTransform},
      {"foxglove.FrameTransforms", Role::kTransforms},
      {"egoexo.Frame", Role::kFrame},
      {"egoexo.GroundTexture", Role::kTexture},
      {"egoexo.GroundMetrics", Role::kMetrics},
      {"egoexo.Tracking", Role::kDerived},
      {"egoexo.Telemetry", Role::kDerived},
      {"foxglove.PoseInFrame", Role::kDerived},
      {"foxglove.PosesInFrame", Role::kDerived},
  };
  if (schema == "foxglove.SceneUpdate")
    return topic == "/ground/tiles" ? Role::kTiles : Role::kSkip;
  const auto it = kRoles.find(schema);
  return it == kRoles.end() ? Role::kSkip : it->second;
}

// A message's time: its `timestamp` ({sec, nsec}) where it has one, else its log time.
double TimeOf(const json& m, uint64_t log_time_ns) {
  if (m.is_object() && m.contains("timestamp") && m["timestamp"].is_object()) {
    const json& t = m["timestamp"];
    if (t.contains("sec") && t["sec"].is_number() && t.contains("nsec") && t["nsec"].is_number())
      return t["sec"].get<double>() + t["nsec"].get<double>() * 1e-9;
  }
  return static_cast<double>(log_time_ns) * 1e-9;
}

// A JSON text nested deeper than this is refused before it is parsed: nlohmann's parser is
// iterative, but copying a value recurses once per level (a message of "[[[[..." would overflow
// the stack), and no message of the read schemas nests deeper than 8.
constexpr int kMaxJsonDepth = 64;
// The largest message read, but for the camera's (a 32 MiB JPEG in base64, with its fields).
constexpr size_t kMaxMessageBytes = size_t{48} << 20;

// Whether `text`'s arrays and objects nest at most `max_depth` deep (strings skipped).
bool NestsAtMost(std::string_view text, int max_depth) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) return false;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return true;
}

double Number(const json& o, const char* key) {
  if (!o.is_object() || !o.contains(key) || !o[key].is_number())
    throw std::invalid_argument(std::string("no number '") + key + "'");
  return o[key].get<double>();
}
// A map id: a whole number that fits 32 bits (else 0, the first map).
uint32_t MapIdOf(const json& o) {
  if (!o.contains("map_id") || !o["map_id"].is_number_unsigned()) return 0;
  const uint64_t v = o["map_id"].get<uint64_t>();
  if (v > UINT32_MAX) throw std::invalid_argument("map_id beyond 32 bits");
  return static_cast<uint32_t>(v);
}

// A float from a JSON number, which must be finite as a float.
float FiniteFloat(const json& v, const char* what) {
  if (!v.is_number()) throw std::invalid_argument(std::string(what) + " is not a number");
  const double d = v.get<double>();
  if (!(std::abs(d) <= 3e38)) throw std::invalid_argument(std::string(what) + " is not finite");
  return static_cast<float>(d);
}

// null (or absent) is NaN.
double NumberOrNan(const json& o, const char* key) {
  return o.is_object() && o.contains(key) && o[key].is_number() ? o[key].get<double>() : NAN;
}

Isometry3 PoseOf(const json& translation, const json& rotation) {
  Isometry3 T = Isometry3::Identity();
  T.translation() =
      Eigen::Vector3d(Number(translation, "x"), Number(translation, "y"), Number(translation, "z"));
  const Eigen::Quaterniond q(Number(rotation, "w"), Number(rotation, "x"), Number(rotation, "y"),
                             Number(rotation, "z"));
  if (!(std::abs(q.norm() - 1) < 1e-3)) throw std::invalid_argument("not a unit quaternion");
  T.linear() = q.normalized().toRotationMatrix();
  return T;
}

Isometry3 Matrix34(const json& m) {
  if (!m.is_array() || m.size() != 12) throw std::invalid_argument("a pose is not 12 numbers");
  Isometry3 T = Isometry3::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      if (!m[r * 4 + c].is_number()) throw std::invalid_argument("a pose is not 12 numbers");
      T.matrix()(r, c) = m[r * 4 + c].get<double>();
    }
  return T;
}

// One transform sample between two frames.
struct Sample {
  double t_s;
  Isometry3 T_parent_child;
};
using Series = std::vector<Sample>;

// The sample nearest to `t_s` within 0.1 s.
const Isometry3* Nearest(const Series& s, double t_s) {
  constexpr double kMaxDt_s = 0.1;
  const auto it = std::lower_bound(s.begin(), s.end(), t_s,
                                   [](const Sample& a, double t) { return a.t_s < t; });
  const Sample* best = nullptr;
  if (it != s.end()) best = &*it;
  if (it != s.begin() && (!best || t_s - (it - 1)->t_s < best->t_s - t_s)) best = &*(it - 1);
  return best && std::abs(best->t_s - t_s) <= kMaxDt_s ? &best->T_parent_child : nullptr;
}

struct Image {
  double t_s;
  uint64_t log_time_ns;
  McapReader::Location where;
  int width, height;
};

struct TileState {
  double appear_s = 0;
  json entity;   // the last SceneEntity (null: deleted)
  json texture;  // the last egoexo.GroundTexture
};

// A tile from its entity's first triangle list and its texture message.
std::shared_ptr<const Mesh> TileMesh(const std::string& id, const TileState& state,
                                     const std::string& where) {
  const json& e = state.entity;
  if (!e.contains("triangles") || !e["triangles"].is_array() || e["triangles"].empty())
    return nullptr;
  const json& tri = e["triangles"][0];
  if (!tri.contains("points") || !tri["points"].is_array() || !tri.contains("indices") ||
      !tri["indices"].is_array() || tri["indices"].size() % 3 != 0)
    throw InputError(where + ": tile " + id + " is not an indexed triangle list");
  Isometry3 T_world_mesh = Isometry3::Identity();
  if (tri.contains("pose") && tri["pose"].is_object())
    T_world_mesh =
        PoseOf(tri["pose"].value("position", json()), tri["pose"].value("orientation", json()));
  if (!IsUsablePose(T_world_mesh))
    throw InputError(where + ": tile " + id + "'s pose is not finite, too far or not a rotation");
  const bool identity = T_world_mesh.matrix() == Eigen::Matrix4d::Identity();
  auto mesh = std::make_shared<Mesh>();
  for (const json& p : tri["points"]) {
    const Eigen::Vector3d p_mesh(Number(p, "x"), Number(p, "y"), Number(p, "z"));
    // As the folder's tiles (recording.cc ReadTile): finite and within 10,000 km.
    const Eigen::Vector3d p_world = identity ? p_mesh : Eigen::Vector3d(T_world_mesh * p_mesh);
    if (!p_world.allFinite() || p_world.cwiseAbs().maxCoeff() > 1e7)
      throw InputError(where + ": tile " + id + " has a vertex that is not finite or too far");
    mesh->positions.push_back(p_world.cast<float>());
  }
  const size_t n = mesh->positions.size();
  const json& idx = tri["indices"];
  for (size_t i = 0; i < idx.size(); i += 3) {
    Eigen::Vector3i t;
    for (int k = 0; k < 3; ++k) {
      if (!idx[i + k].is_number_unsigned() || idx[i + k].get<uint64_t>() >= n)
        throw InputError(where + ": tile " + id + " has an index outside its points");
      t[k] = static_cast<int>(idx[i + k].get<uint64_t>());
    }
    mesh->triangles.push_back(t);
  }
  const json& tex = state.texture;
  if (tex.is_object() && tex.contains("uvs") && tex["uvs"].is_array() &&
      tex["uvs"].size() == 2 * n && tex.contains("png") && tex["png"].is_string()) {
    for (size_t i = 0; i < n; ++i) {
      mesh->uvs.emplace_back(FiniteFloat(tex["uvs"][2 * i], "a uv"),
                             FiniteFloat(tex["uvs"][2 * i + 1], "a uv"));
    }
    const auto png = FromBase64(tex["png"].get<std::string>());
    if (!png) throw InputError(where + ": tile " + id + "'s texture is not base64");
    if (!png->empty()) SetTileTexture(*png, where + " tile " + id + "'s texture", mesh.get());
  }
  if (!mesh->texture) {
    // Another writer's tile: its colour (the mean of its vertex colours, else its own colour).
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    int count = 0;
    if (tri.contains("colors") && tri["colors"].is_array()) {
      for (const json& c : tri["colors"]) {
        sum += Eigen::Vector3f(NumberOrNan(c, "r"), NumberOrNan(c, "g"), NumberOrNan(c, "b"));
        ++count;
      }
    } else if (tri.contains("color")) {
      const json& c = tri["color"];
      sum = Eigen::Vector3f(NumberOrNan(c, "r"), NumberOrNan(c, "g"), NumberOrNan(c, "b"));
      count = 1;
    }
    Material m;
    m.albedo = count > 0 && sum.allFinite() ? Eigen::Vector3f(sum / count)
                                            : Eigen::Vector3f(0.6f, 0.6f, 0.6f);
    m.albedo = m.albedo.cwiseMax(0.0f).cwiseMin(1.0f);
    mesh->materials = {m};
    mesh->uvs.clear();
  }
  mesh->ComputeVertexNormals();
  return mesh;
}

ground::FrameMetrics MetricsOf(const json& m) {
  ground::FrameMetrics out;
  const double frame_index = NumberOrNan(m, "frame_index");
  out.frame_index = frame_index >= 0 && frame_index < 1e18 ? static_cast<uint64_t>(frame_index) : 0;
  out.t_s = Number(m, "t_s");
  out.map_id = MapIdOf(m);
  const auto integer = [&](const char* key) {
    return m.contains(key) && m[key].is_number_integer() ? m[key].get<int>() : 0;
  };
  out.points = integer("points");
  out.candidates = integer("candidates");
  out.inliers = integer("inliers");
  out.success = m.contains("success") && m["success"].is_boolean() && m["success"].get<bool>();
  out.inlier_fraction = NumberOrNan(m, "inlier_fraction");
  if (out.inlier_fraction < 0 || out.inlier_fraction > 1)
    throw std::invalid_argument("inlier_fraction outside [0, 1]");
  out.rmse_u = NumberOrNan(m, "rmse_u");
  out.normal_drift_deg = NumberOrNan(m, "normal_drift_deg");
  out.altitude_u = NumberOrNan(m, "altitude_u");
  out.altitude_drift_u = NumberOrNan(m, "altitude_drift_u");
  out.ms = m.contains("ms") && m["ms"].is_number() ? m["ms"].get<double>() : 0;
  if (!std::isfinite(out.t_s) || !std::isfinite(out.ms)) throw std::invalid_argument("not finite");
  return out;
}

RecordedFrame FrameOf(const json& m) {
  RecordedFrame f;
  if (!m.contains("number") || !m["number"].is_number_unsigned())
    throw std::invalid_argument("no frame number");
  f.number = m["number"].get<uint64_t>();
  f.t_s = Number(m, "t_s");
  f.pose_valid =
      m.contains("pose_valid") && m["pose_valid"].is_boolean() && m["pose_valid"].get<bool>();
  const auto state = m.contains("tracking_state") && m["tracking_state"].is_string()
                         ? proto::ParseSceneTracking(m["tracking_state"].get<std::string>())
                         : std::nullopt;
  if (!state) throw std::invalid_argument("no known tracking_state");
  f.tracking_state = *state;
  f.T_world_cam = Matrix34(m.value("T_world_cam", json()));
  f.T_world_body = Matrix34(m.value("T_world_body", json()));
  if (!IsUsablePose(f.T_world_cam) || !IsUsablePose(f.T_world_body))
    throw std::invalid_argument("a pose that is not finite, too far or not a rotation");
  f.altitude_m = NumberOrNan(m, "altitude_m");
  if (std::isfinite(f.altitude_m)) {
    const auto source = m.contains("altitude_source") && m["altitude_source"].is_string()
                            ? proto::ParseAltitudeSource(m["altitude_source"].get<std::string>())
                            : std::nullopt;
    if (!source) throw std::invalid_argument("no known altitude_source");
    f.altitude_source = *source;
  }
  f.map_id = MapIdOf(m);
  return f;
}

std::string Seconds(double t_s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.3f s", t_s);
  return text;
}

// What the scan of an MCAP's messages collects (ReadMcapRecording's first half).
struct Scanned {
  std::set<std::string> skipped;                     // channels not read, named
  std::map<uint16_t, std::vector<Image>> images_of;  // by channel: one is the camera
  std::optional<json> calibration;
  std::map<uint64_t, RecordedFrame> exact;                           // egoexo.Frame by log time
  std::map<std::pair<std::string, std::string>, Series> transforms;  // (parent, child)
  std::map<std::string, TileState> tiles;                            // by entity id
  std::vector<ground::FrameMetrics> metrics;
};

// The messages read, as a Recording (ReadMcapRecording's second half).
Recording ToRecording(const std::string& path, std::shared_ptr<McapReader> reader, Scanned in,
                      const McapReader::Scan& scan, const Isometry3& T_body_cam) {
  auto& [skipped, images_of, calibration, exact, transforms, tiles, metrics] = in;
  Recording r;
  r.dir = path;
  r.bookmarks_path = path + ".bookmarks.json";
  r.source =
      "MCAP" + (reader->library().empty() ? std::string() : " written by " + reader->library());
  if (!calibration)
    throw InputError(path + " has no foxglove.CameraCalibration message: the views need the " +
                     "camera's intrinsics (proto/MCAP.md \"Replay\")");
  {
    const json& c = *calibration;
    const json K = c.value("K", json());
    const json D = c.value("D", json::array());
    if (!K.is_array() || K.size() != 9)
      throw InputError(path + ": the camera calibration's K is not 9 numbers");
    if (!D.is_array()) throw InputError(path + ": the camera calibration's D is not a list");
    const std::string model = c.value("distortion_model", "");
    if (!D.empty() && model != "plumb_bob" && model != "rational_polynomial")
      throw InputError(path + ": the camera calibration's distortion model '" + model +
                       "' is not plumb_bob");
    json camera = {{"width", c.value("width", json())},
                   {"height", c.value("height", json())},
                   {"fx", K[0]},
                   {"fy", K[4]},
                   {"cx", K[2]},
                   {"cy", K[5]}};
    const char* names[] = {"k1", "k2", "p1", "p2", "k3"};
    for (size_t i = 0; i < 5; ++i) camera[names[i]] = i < D.size() ? D[i] : json(0.0);
    r.camera = CameraFromJson(camera, path + " (foxglove.CameraCalibration)");
  }
  if (images_of.empty())
    throw InputError(path + " holds no camera frames (no foxglove.CompressedImage messages)");
  // One camera: the channel on /camera/image, else the first; the others are named as skipped.
  uint16_t camera_channel = images_of.begin()->first;
  for (const auto& [id, list] : images_of) {
    if (reader->channels().at(id).topic == "/camera/image") camera_channel = id;
  }
  for (const auto& [id, list] : images_of) {
    if (id != camera_channel)
      skipped.insert(reader->channels().at(id).topic +
                     " (a second camera; this server replays one)");
  }
  std::vector<Image> images = std::move(images_of[camera_channel]);
  std::stable_sort(images.begin(), images.end(),
                   [](const Image& a, const Image& b) { return a.t_s < b.t_s; });
  for (auto& [key, series] : transforms)
    std::stable_sort(series.begin(), series.end(),
                     [](const Sample& a, const Sample& b) { return a.t_s < b.t_s; });
  const auto series = [&](const char* parent, const char* child) -> const Series* {
    const auto it = transforms.find({parent, child});
    return it == transforms.end() ? nullptr : &it->second;
  };
  const Series* world_base = series("world", "base_link");
  const Series* base_cam = series("base_link", "camera");
  const Series* world_cam = series("world", "camera");
  size_t posed = 0;
  for (size_t i = 0; i < images.size(); ++i) {
    const Image& im = images[i];
    if (im.width != r.camera.K.width || im.height != r.camera.K.height)
      throw InputError(path + ": the frame at " + Seconds(im.t_s) + " is " +
                       std::to_string(im.width) + "x" + std::to_string(im.height) +
                       ", but the calibration's camera is " + std::to_string(r.camera.K.width) +
                       "x" + std::to_string(r.camera.K.height));
    RecordedFrame f;
    const auto ours = exact.find(im.log_time_ns);
    if (ours != exact.end()) {
      f = ours->second;
    } else {
      f.number = i + 1;
      f.t_s = im.t_s;
      const Isometry3* T_wb = world_base ? Nearest(*world_base, im.t_s) : nullptr;
      const Isometry3* T_bc = base_cam ? Nearest(*base_cam, im.t_s) : nullptr;
      if (!T_bc && base_cam && !base_cam->empty())
        T_bc = &base_cam->back().T_parent_child;  // static
      const Isometry3* T_wc = world_cam ? Nearest(*world_cam, im.t_s) : nullptr;
      if (T_wb) {
        f.T_world_body = *T_wb;
        f.T_world_cam = *T_wb * (T_bc ? *T_bc : T_body_cam);
        f.pose_valid = true;
      } else if (T_wc) {
        f.T_world_cam = *T_wc;
        f.T_world_body = *T_wc * T_body_cam.inverse();
        f.pose_valid = true;
      }
      // Each transform is usable; their product may still not be (translations near the limit).
      if (f.pose_valid && (!IsUsablePose(f.T_world_cam) || !IsUsablePose(f.T_world_body))) {
        f.pose_valid = false;
        f.T_world_cam = f.T_world_body = Isometry3::Identity();
      }
      f.tracking_state =
          f.pose_valid ? proto::SceneTracking::kExternal : proto::SceneTracking::kNoPose;
    }
    f.mcap_at = im.where;
    if (!r.frames.empty() && f.t_s < r.frames.back().t_s)
      throw InputError(path + ": the frame at " + Seconds(im.t_s) + " goes back in time");
    posed += f.pose_valid;
    r.frames.push_back(f);
  }
  if (posed == 0) {
    r.notes.push_back(
        path + ": no frame has a pose (no egoexo.Frame, and no world -> base_link or " +
        "world -> camera transform within 0.1 s of a frame): the views show the " + "camera only");
  }
  // The ground: tiles in the order of their ids, as the folder's by file name.
  auto ground = std::make_shared<ground::GroundSnapshot>();
  ground->version = 1;
  int64_t other = 0;  // keys for another writer's entity ids, after every tile key
  for (const auto& [id, state] : tiles) {
    if (state.entity.is_null()) continue;
    const std::optional<int64_t> key = TileKeyOf(id);
    std::shared_ptr<const Mesh> mesh;
    try {
      mesh = TileMesh(id, state, path);
    } catch (const InputError&) {
      throw;
    } catch (const std::exception& e) {
      throw InputError(path + ": tile " + id + ": " + e.what());
    }
    if (!mesh) continue;
    ground->triangles += mesh->num_triangles();
    ground::GroundTileMesh tile{1, mesh};
    r.ground_by_time.emplace_back(state.appear_s, tile);
    ground->tiles[key ? *key : INT64_MAX - other++] = std::move(tile);
  }
  std::stable_sort(r.ground_by_time.begin(), r.ground_by_time.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  if (!ground->tiles.empty()) r.ground = std::move(ground);
  r.ground_metrics = std::move(metrics);
  if (!skipped.empty()) {
    std::string list;
    for (const std::string& s : skipped) list += (list.empty() ? "" : ", ") + s;
    r.notes.push_back(path + ": skipped channels this server does not read: " + list);
  }
  if (!scan.complete) {
    r.notes.push_back(path + ": " + scan.ended_early + ": replaying its " +
                      std::to_string(r.frames.size()) + " complete frames");
  }
  r.mcap = std::move(reader);
  return r;
}

}  // namespace

Recording ReadMcapRecording(const std::string& path, const Isometry3& T_body_cam) {
  auto opened = McapReader::Open(path);
  if (!opened.ok()) throw InputError(opened.error().message);
  std::shared_ptr<McapReader> reader = std::move(opened).value();

  std::map<uint16_t, Role> roles;
  Scanned in;
  auto& [skipped, images_of, calibration, exact, transforms, tiles, metrics] = in;
  JpegCodec codec;

  const auto role_of = [&](uint16_t channel_id) {
    const auto known = roles.find(channel_id);
    if (known != roles.end()) return known->second;
    const McapReader::Channel& ch = reader->channels().at(channel_id);
    const auto schema = reader->schemas().find(ch.schema_id);
    const std::string schema_name = schema != reader->schemas().end() ? schema->second.name : "";
    Role role = RoleOf(schema_name, ch.topic);
    if (role != Role::kSkip && role != Role::kDerived && ch.message_encoding != "json") {
      throw InputError(path + ": channel " + ch.topic + " (" + schema_name + ") is '" +
                       ch.message_encoding +
                       "' encoded; this server reads JSON-encoded channels (proto/MCAP.md)");
    }
    if (role == Role::kSkip)
      skipped.insert(ch.topic + " (" + (schema_name.empty() ? "no schema" : schema_name) + ", " +
                     ch.message_encoding + ")");
    roles[channel_id] = role;
    return role;
  };

  const auto on_message = [&](const McapReader::Message& m) {
    const Role role = role_of(m.channel_id);
    if (role == Role::kSkip || role == Role::kDerived) return;
    const std::string& topic = reader->channels().at(m.channel_id).topic;
    const auto where = [&](double t_s) { return path + ": " + topic + " at " + Seconds(t_s); };
    const double log_time_s = static_cast<double>(m.log_time_ns) * 1e-9;
    if (role != Role::kImage && m.data.size() > kMaxMessageBytes)
      throw InputError(where(log_time_s) + ": a message of " + std::to_string(m.data.size() >> 20) +
                       " MiB; at most 48 MiB are read");
    if (!NestsAtMost(m.data, kMaxJsonDepth))
      throw InputError(where(log_time_s) + ": a message nested deeper than 64 levels");
    json msg = json::parse(m.data.begin(), m.data.end(), nullptr, false);
    const double t_s = TimeOf(msg, m.log_time_ns);
    if (msg.is_discarded() || !msg.is_object())
      throw InputError(where(t_s) + ": a message that is not a JSON object");
    try {
      switch (role) {
        case Role::kImage: {
          const std::string format = msg.value("format", "");
          if (format != "jpeg" && format != "jpg")
            throw std::invalid_argument("a '" + format +
                                        "' image; this server replays JPEG frames");
          if (!msg.contains("data") || !msg["data"].is_string())
            throw std::invalid_argument("no base64 'data'");
          const auto jpeg = FromBase64(msg["data"].get<std::string>());
          if (!jpeg) throw std::invalid_argument("'data' is not base64");
          if (jpeg->size() > kMaxRecordedFrameBytes)
            throw std::invalid_argument("a frame over 32 MiB");
          const auto size =
              codec.Size(reinterpret_cast<const uint8_t*>(jpeg->data()), jpeg->size());
          if (!size.ok()) throw std::invalid_argument(size.error().message);
          images_of[m.channel_id].push_back(
              {t_s, m.log_time_ns, m.where, size.value().first, size.value().second});
          break;
        }
        case Role::kCalibration:
          if (!calibration) calibration = std::move(msg);
          break;
        case Role::kFrame:
          exact[m.log_time_ns] = FrameOf(msg);
          break;
        case Role::kTransform:
        case Role::kTransforms: {
          const json list = role == Role::kTransform ? json::array({msg})
                                                     : msg.value("transforms", json::array());
          for (const json& tf : list) {
            const std::string parent = tf.value("parent_frame_id", "");
            const std::string child = tf.value("child_frame_id", "");
            const Isometry3 T =
                PoseOf(tf.value("translation", json()), tf.value("rotation", json()));
            if (!IsUsablePose(T)) throw std::invalid_argument("a transform too far");
            transforms[{parent, child}].push_back({TimeOf(tf, m.log_time_ns), T});
          }
          break;
        }
        case Role::kTiles:
          for (const json& d : msg.value("deletions", json::array())) {
            if (d.value("type", -1) == 0) {
              const auto it = tiles.find(d.value("id", ""));
              if (it != tiles.end()) it->second.entity = nullptr;
            } else if (d.value("type", -1) == 1) {
              for (auto& [id, tile] : tiles) tile.entity = nullptr;  // all
            }
          }
          for (const json& e : msg.value("entities", json::array())) {
            const std::string id = e.value("id", "");
            auto [it, added] = tiles.try_emplace(id);
            if (added || it->second.entity.is_null()) it->second.appear_s = t_s;
            it->second.entity = e;
          }
          break;
        case Role::kTexture: {
          const std::string id = msg.value("id", "");
          tiles[id].texture = std::move(msg);
        } break;
        case Role::kMetrics: {
          const ground::FrameMetrics g = MetricsOf(msg);
          if (!metrics.empty() && g.t_s < metrics.back().t_s)
            throw std::invalid_argument("ground metrics going back in time");
          metrics.push_back(g);
          break;
        }
        default:
          break;
      }
    } catch (const InputError&) {
      throw;
    } catch (const std::exception& e) {  // json's type errors, stod, ours
      throw InputError(where(t_s) + ": " + e.what());
    }
  };
  const auto scan = reader->ReadAll(on_message);
  if (!scan.ok()) throw InputError(scan.error().message);

  // What is left only converts what was read; a JSON type error in it (a field of another type
  // than the schema's) is the file's problem, named as such.
  try {
    return ToRecording(path, reader, std::move(in), *scan, T_body_cam);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": " + e.what());
  }
}

Expected<std::string> McapFrameJpeg(const Recording& recording, const RecordedFrame& frame) {
  if (!recording.mcap) return Error{"bad_mcap", "not an MCAP recording"};
  Expected<std::string> data = recording.mcap->MessageAt(frame.mcap_at);
  if (!data.ok()) return data.error();
  const json msg = json::parse(data.value(), nullptr, false);
  if (msg.is_discarded() || !msg.is_object() || !msg.contains("data") || !msg["data"].is_string())
    return Error{"bad_mcap", recording.dir + ": a frame's message changed since it was read"};
  auto jpeg = FromBase64(msg["data"].get<std::string>());
  if (!jpeg || jpeg->size() > kMaxRecordedFrameBytes)
    return Error{"bad_mcap", recording.dir + ": a frame's message changed since it was read"};
  return std::move(*jpeg);
}

}  // namespace egoexo::server
