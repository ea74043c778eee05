#include "mcap_export.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "egoexo/common/files.h"
#include "mcap_writer.h"

namespace egoexo::server {
namespace {

using nlohmann::json;

// Minimal JSON schemas of the Foxglove types used (Foxglove recognises them by name; the schema
// text tells other readers the fields).
json Object(const json& properties) { return {{"type", "object"}, {"properties", properties}}; }
const json kTime = Object({{"sec", {{"type", "integer"}}}, {"nsec", {{"type", "integer"}}}});
const json kVec3 =
    Object({{"x", {{"type", "number"}}}, {"y", {{"type", "number"}}}, {"z", {{"type", "number"}}}});
const json kQuat = Object({{"x", {{"type", "number"}}},
                           {"y", {{"type", "number"}}},
                           {"z", {{"type", "number"}}},
                           {"w", {{"type", "number"}}}});
const json kPose = Object({{"position", kVec3}, {"orientation", kQuat}});
const json kString = {{"type", "string"}};
const json kNumbers = {{"type", "array"}, {"items", {{"type", "number"}}}};

uint64_t Nanoseconds(double t_s) {
  return t_s <= 0 ? 0 : static_cast<uint64_t>(std::llround(t_s * 1e9));
}
// Foxglove's time: whole seconds and nanoseconds, from the same rounding as the log time.
json TimeOf(double t_s) {
  const uint64_t ns = Nanoseconds(t_s);
  return {{"sec", ns / 1000000000}, {"nsec", ns % 1000000000}};
}
json Vec3(const Eigen::Vector3d& v) { return {{"x", v.x()}, {"y", v.y()}, {"z", v.z()}}; }
json Quat(const Eigen::Quaterniond& q) {
  return {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}};
}
json PoseOf(const Isometry3& T) {
  return {{"position", Vec3(T.translation())},
          {"orientation", Quat(Eigen::Quaterniond(T.linear()).normalized())}};
}

// A tile as a triangle list: its vertices (placed in `world` by T_world_mesh), the texture's
// colour at each vertex.
json TileEntity(const std::string& id, double t_s, const Mesh& mesh,
                const Isometry3& T_world_mesh) {
  json points = json::array(), colors = json::array(), indices = json::array();
  const bool textured = mesh.texture && mesh.uvs.size() == mesh.positions.size() &&
                        mesh.texture->width > 0 && mesh.texture->height > 0;
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    const Eigen::Vector3f& p = mesh.positions[i];
    points.push_back({{"x", p.x()}, {"y", p.y()}, {"z", p.z()}});
    Eigen::Vector3f rgb(0.6f, 0.6f, 0.6f);
    if (textured) {
      const Texture& tex = *mesh.texture;
      const int x = std::clamp(static_cast<int>(mesh.uvs[i].x() * tex.width), 0, tex.width - 1);
      const int y = std::clamp(static_cast<int>(mesh.uvs[i].y() * tex.height), 0, tex.height - 1);
      const uint8_t* c = &tex.rgb[(static_cast<size_t>(y) * tex.width + x) * 3];
      rgb = Eigen::Vector3f(c[0], c[1], c[2]) / 255.0f;
    }
    colors.push_back({{"r", rgb.x()}, {"g", rgb.y()}, {"b", rgb.z()}, {"a", 1.0}});
  }
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) indices.push_back(t[k]);
  }
  json triangles = {{"pose", PoseOf(T_world_mesh)},
                    {"points", points},
                    {"color", {{"r", 0.6}, {"g", 0.6}, {"b", 0.6}, {"a", 1.0}}},
                    {"colors", colors},
                    {"indices", indices}};
  return {{"timestamp", TimeOf(t_s)},
          {"frame_id", "world"},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},  // until replaced
          {"frame_locked", true},
          {"metadata", json::array()},
          {"arrows", json::array()},
          {"cubes", json::array()},
          {"spheres", json::array()},
          {"cylinders", json::array()},
          {"lines", json::array()},
          {"triangles", json::array({triangles})},
          {"texts", json::array()},
          {"models", json::array()}};
}

// A pose as its 3x4 matrix [R | t], row by row: exact in JSON (each double prints in full), so a
// replay of the MCAP draws from the very poses the folder holds (a quaternion would round).
json Matrix34(const Isometry3& T) {
  json m = json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m.push_back(T.matrix()(r, c));
  return m;
}

// A tile's texture as PNG (lossless), and its uvs, for the replay (Foxglove draws the colours).
json TextureJson(const std::string& id, const Mesh& mesh) {
  json uvs = json::array();
  for (const Eigen::Vector2f& uv : mesh.uvs) {
    uvs.push_back(uv.x());
    uvs.push_back(uv.y());
  }
  std::string png;
  if (mesh.texture && mesh.texture->width > 0 && mesh.texture->height > 0) {
    const Texture& tex = *mesh.texture;
    const cv::Mat rgb(tex.height, tex.width, CV_8UC3, const_cast<uint8_t*>(tex.rgb.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    std::vector<uint8_t> bytes;
    if (cv::imencode(".png", bgr, bytes)) png.assign(bytes.begin(), bytes.end());
  }
  return {{"id", id}, {"uvs", uvs}, {"png", Base64(png)}};
}

json MetricsJson(const ground::FrameMetrics& m) {
  const auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  return {{"frame_index", m.frame_index},
          {"t_s", m.t_s},
          {"map_id", m.map_id},
          {"points", m.points},
          {"candidates", m.candidates},
          {"inliers", m.inliers},
          {"altitude_drift_u", number(m.altitude_drift_u)},
          {"ms", m.ms},
          {"success", m.success},
          {"inlier_fraction", number(m.inlier_fraction)},
          {"rmse_u", number(m.rmse_u)},
          {"normal_drift_deg", number(m.normal_drift_deg)},
          {"altitude_u", number(m.altitude_u)}};
}

}  // namespace

std::string Base64(std::string_view bytes) {
  static const char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (static_cast<uint8_t>(bytes[i]) << 16) |
                       (static_cast<uint8_t>(bytes[i + 1]) << 8) |
                       static_cast<uint8_t>(bytes[i + 2]);
    for (int k = 3; k >= 0; --k) out.push_back(kAlphabet[(v >> (6 * k)) & 63]);
  }
  if (i < bytes.size()) {
    const bool two = i + 1 < bytes.size();
    const uint32_t v = (static_cast<uint8_t>(bytes[i]) << 16) |
                       (two ? static_cast<uint8_t>(bytes[i + 1]) << 8 : 0);
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(two ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

std::string TileStem(int64_t key) {
  return std::to_string(static_cast<int32_t>(key >> 32)) + "_" +
         std::to_string(static_cast<int32_t>(key & 0xFFFFFFFF));
}

std::string TileId(int64_t key) { return "tile_" + TileStem(key); }

std::optional<int64_t> TileKeyOf(std::string_view id) {
  if (id.substr(0, 5) == "tile_") id.remove_prefix(5);
  const size_t sep = id.find('_', 1);
  if (sep == std::string_view::npos) return std::nullopt;
  const auto whole = [](std::string_view text) -> std::optional<int32_t> {
    int32_t v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || end != text.data() + text.size() || text.empty()) return std::nullopt;
    return v;
  };
  const auto tx = whole(id.substr(0, sep)), ty = whole(id.substr(sep + 1));
  if (!tx || !ty) return std::nullopt;
  return (static_cast<int64_t>(*tx) << 32) | static_cast<uint32_t>(*ty);
}

McapDive::McapDive(McapWriter* writer, const CameraModel& camera) : w_(writer), camera_(camera) {
  auto channel = [&](const std::string& schema, const json& fields, const std::string& topic) {
    return w_->AddChannel(w_->AddSchema(schema, "jsonschema", Object(fields).dump()), topic,
                          "json");
  };
  image_ = channel("foxglove.CompressedImage",
                   {{"timestamp", kTime},
                    {"frame_id", kString},
                    {"data", {{"type", "string"}, {"contentEncoding", "base64"}}},
                    {"format", kString}},
                   "/camera/image");
  calibration_ = channel("foxglove.CameraCalibration",
                         {{"timestamp", kTime},
                          {"frame_id", kString},
                          {"width", {{"type", "integer"}}},
                          {"height", {{"type", "integer"}}},
                          {"distortion_model", kString},
                          {"D", kNumbers},
                          {"K", kNumbers},
                          {"R", kNumbers},
                          {"P", kNumbers}},
                         "/camera/calibration");
  tf_ = channel("foxglove.FrameTransform",
                {{"timestamp", kTime},
                 {"parent_frame_id", kString},
                 {"child_frame_id", kString},
                 {"translation", kVec3},
                 {"rotation", kQuat}},
                "/tf");
  pose_ = channel("foxglove.PoseInFrame",
                  {{"timestamp", kTime}, {"frame_id", kString}, {"pose", kPose}}, "/vehicle/pose");
  path_ = channel("foxglove.PosesInFrame",
                  {{"timestamp", kTime},
                   {"frame_id", kString},
                   {"poses", {{"type", "array"}, {"items", kPose}}}},
                  "/vehicle/path");
  tiles_ = channel("foxglove.SceneUpdate",
                   {{"deletions", {{"type", "array"}}}, {"entities", {{"type", "array"}}}},
                   "/ground/tiles");
  frame_ = channel("egoexo.Frame",
                   {{"number", {{"type", "integer"}}},
                    {"t_s", {{"type", "number"}}},
                    {"pose_valid", {{"type", "boolean"}}},
                    {"tracking_state", kString},
                    {"T_world_cam", kNumbers},
                    {"T_world_body", kNumbers},
                    {"altitude_m", {{"type", {"number", "null"}}}},
                    {"altitude_source", kString},
                    {"map_id", {{"type", "integer"}}}},
                   "/egoexo/frame");
  texture_ = channel("egoexo.GroundTexture",
                     {{"id", kString},
                      {"uvs", kNumbers},
                      {"png", {{"type", "string"}, {"contentEncoding", "base64"}}}},
                     "/egoexo/ground_texture");
  telemetry_ = channel("egoexo.Telemetry",
                       {{"t_s", {{"type", "number"}}},
                        {"depth_m", {{"type", {"number", "null"}}}},
                        {"altitude_m", {{"type", {"number", "null"}}}},
                        {"altitude_source", kString},
                        {"world_up_source", kString},
                        {"heading_north", {{"type", "boolean"}}},
                        {"scale", {{"type", {"object", "null"}}}}},
                       "/egoexo/telemetry");
  tracking_ = channel("egoexo.Tracking", {{"state", kString}, {"map_id", {{"type", "integer"}}}},
                      "/egoexo/tracking");
  metrics_ = channel("egoexo.GroundMetrics",
                     {{"t_s", {{"type", "number"}}},
                      {"success", {{"type", "boolean"}}},
                      {"inlier_fraction", {{"type", "number"}}},
                      {"rmse_u", {{"type", "number"}}},
                      {"normal_drift_deg", {{"type", "number"}}},
                      {"altitude_u", {{"type", "number"}}}},
                     "/egoexo/ground_metrics");
}

void McapDive::Put(uint16_t channel, double t_s, const nlohmann::json& message) {
  w_->Write(channel, Nanoseconds(t_s), Nanoseconds(t_s), message.dump());
}

void McapDive::Frame(const RecordedFrame& f, std::string_view jpeg) {
  if (frames_ == 0) {  // the calibration once, at the first frame's time
    const CameraModel& cam = camera_;
    const auto& d = cam.distortion;
    Put(calibration_, f.t_s,
        {{"timestamp", TimeOf(f.t_s)},
         {"frame_id", "camera"},
         {"width", cam.K.width},
         {"height", cam.K.height},
         {"distortion_model", "plumb_bob"},
         {"D", {d.k1, d.k2, d.p1, d.p2, d.k3}},
         {"K", {cam.K.fx, 0, cam.K.cx, 0, cam.K.fy, cam.K.cy, 0, 0, 1}},
         {"R", {1, 0, 0, 0, 1, 0, 0, 0, 1}},
         {"P", {cam.K.fx, 0, cam.K.cx, 0, 0, cam.K.fy, cam.K.cy, 0, 0, 0, 1, 0}}});
  }
  ++frames_;
  Put(image_, f.t_s,
      {{"timestamp", TimeOf(f.t_s)},
       {"frame_id", "camera"},
       {"data", Base64(jpeg)},
       {"format", "jpeg"}});
  Put(frame_, f.t_s,
      {{"number", f.number},
       {"t_s", f.t_s},
       {"pose_valid", f.pose_valid},
       {"tracking_state", proto::ToString(f.tracking_state)},
       {"T_world_cam", Matrix34(f.T_world_cam)},
       {"T_world_body", Matrix34(f.T_world_body)},
       {"altitude_m", std::isfinite(f.altitude_m) ? json(f.altitude_m) : json(nullptr)},
       {"altitude_source", proto::ToString(f.altitude_source)},
       {"map_id", f.map_id}});
  if (static_cast<int>(f.tracking_state) != last_state_) {
    last_state_ = static_cast<int>(f.tracking_state);
    Put(tracking_, f.t_s, {{"state", proto::ToString(f.tracking_state)}, {"map_id", f.map_id}});
  }
  if (f.pose_valid) {
    const auto transform = [&](const char* parent, const char* child, const Isometry3& T) {
      Put(tf_, f.t_s,
          {{"timestamp", TimeOf(f.t_s)},
           {"parent_frame_id", parent},
           {"child_frame_id", child},
           {"translation", Vec3(T.translation())},
           {"rotation", Quat(Eigen::Quaterniond(T.linear()).normalized())}});
    };
    transform("world", "base_link", f.T_world_body);
    transform("base_link", "camera", f.T_world_body.inverse() * f.T_world_cam);
    Put(pose_, f.t_s,
        {{"timestamp", TimeOf(f.t_s)}, {"frame_id", "world"}, {"pose", PoseOf(f.T_world_body)}});
    path_poses_.push_back(PoseOf(f.T_world_body));
  }
  last_t_s_ = f.t_s;
  if (f.t_s - path_sent_s_ >= 5.0) Path();
}

void McapDive::Path() {
  Put(path_, last_t_s_,
      {{"timestamp", TimeOf(last_t_s_)}, {"frame_id", "world"}, {"poses", path_poses_}});
  path_sent_s_ = last_t_s_;
}

void McapDive::Tile(double t_s, const std::string& id, const Mesh& mesh,
                    const Isometry3& T_world_mesh) {
  Put(tiles_, t_s,
      {{"deletions", json::array()},
       {"entities", json::array({TileEntity(id, t_s, mesh, T_world_mesh)})}});
  Put(texture_, t_s, TextureJson(id, mesh));
  ++tiles_written_;
}

void McapDive::RemoveTile(double t_s, const std::string& id) {
  // SceneEntityDeletion: type 0 = the entity with this id.
  Put(tiles_, t_s,
      {{"deletions", json::array({{{"timestamp", TimeOf(t_s)}, {"type", 0}, {"id", id}}})},
       {"entities", json::array()}});
}

void McapDive::Metrics(const ground::FrameMetrics& m) { Put(metrics_, m.t_s, MetricsJson(m)); }

void McapDive::Telemetry(const SceneState& s) {
  const auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  const double t_s = s.camera ? s.camera->t_s : 0.0;
  json m = {{"t_s", t_s},
            {"depth_m", number(s.depth_m)},
            {"altitude_m", number(s.altitude_m)},
            {"altitude_source", proto::ToString(s.altitude_source)},
            {"world_up_source", s.world_up_source},
            {"heading_north", s.heading_north}};
  if (s.scale) {
    m["scale"] = {{"m_per_unit", s.scale->value},
                  {"source", s.scale->source},
                  {"confidence", s.scale->confidence},
                  {"samples", s.scale->samples},
                  {"fixed", s.scale->fixed}};
  } else {
    m["scale"] = nullptr;
  }
  Put(telemetry_, t_s, m);
}

void McapDive::Finish() {
  if (frames_ > 0 && path_sent_s_ != last_t_s_) Path();
}

std::optional<std::string> ExportMcap(const Recording& rec, const std::string& path,
                                      McapExportStats* stats,
                                      const std::function<void(int, int)>& progress) {
  if (std::ifstream(path).good())
    return path + " exists: choose another name (nothing overwritten)";
  const std::string partial = path + ".partial";
  McapWriter w;
  if (!w.Open(partial)) return w.error();
  // Any failure removes the partial file; its name says it was never complete anyway.
  const auto fail = [&](const std::string& why) -> std::optional<std::string> {
    std::remove(partial.c_str());
    return why;
  };
  McapDive dive(&w, rec.camera);
  // Tiles by the time they first appeared, named by their key in the last snapshot.
  std::map<const Mesh*, std::string> tile_names;
  if (rec.ground) {
    for (const auto& [key, tile] : rec.ground->tiles) tile_names[tile.mesh.get()] = TileId(key);
  }
  size_t next_tile = 0, next_metrics = 0;
  const int total = static_cast<int>(rec.frames.size());
  for (int i = 0; i < total && w.error().empty(); ++i) {
    const RecordedFrame& f = rec.frames[i];
    // What happened up to this frame first: messages in time order.
    for (; next_tile < rec.ground_by_time.size() && rec.ground_by_time[next_tile].first <= f.t_s;
         ++next_tile) {
      const auto& [t_s, tile] = rec.ground_by_time[next_tile];
      const auto name = tile_names.find(tile.mesh.get());
      dive.Tile(t_s, name != tile_names.end() ? name->second : "tile_" + std::to_string(next_tile),
                *tile.mesh, Isometry3::Identity());  // recorded tiles are in world coordinates
    }
    for (;
         next_metrics < rec.ground_metrics.size() && rec.ground_metrics[next_metrics].t_s <= f.t_s;
         ++next_metrics)
      dive.Metrics(rec.ground_metrics[next_metrics]);
    const Expected<std::string> jpeg =
        ReadSmallFile(std::filesystem::path(rec.dir) / f.file, kMaxRecordedFrameBytes);
    if (!jpeg.ok()) return fail(jpeg.error().message);
    dive.Frame(f, jpeg.value());
    if (progress) progress(i + 1, total);
  }
  for (; next_metrics < rec.ground_metrics.size(); ++next_metrics)
    dive.Metrics(rec.ground_metrics[next_metrics]);
  dive.Finish();
  if (!w.Close()) return fail(w.error());
  // link() fails where `path` appeared meanwhile: still nothing overwritten.
  if (::link(partial.c_str(), path.c_str()) != 0)
    return fail("cannot create " + path + ": " + std::strerror(errno));
  std::remove(partial.c_str());
  if (stats) {
    stats->messages = w.messages();
    stats->bytes = w.bytes_written();
    stats->frames = dive.frames();
    stats->tiles = dive.tiles();
  }
  return std::nullopt;
}

}  // namespace egoexo::server
