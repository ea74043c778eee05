// A recorded dive (recording.h) as an MCAP file for Foxglove and other robotics tools (issue 25;
// the channels and schemas are documented in proto/MCAP.md). Foxglove's well-known schemas, JSON
// encoded:
//   /camera/image        foxglove.CompressedImage   the camera's own JPEG, as recorded
//   /camera/calibration  foxglove.CameraCalibration the recording's camera (plumb_bob)
//   /tf                  foxglove.FrameTransform    world -> base_link (the vehicle), base_link ->
//                                                   camera, per frame with a pose
//   /vehicle/pose        foxglove.PoseInFrame       the vehicle in `world`, per frame with a pose
//   /vehicle/path        foxglove.PosesInFrame      the path so far, every 5 s of dive time
//   /ground/tiles        foxglove.SceneUpdate       each fused tile (its last state) when it first
//                                                   appeared: one entity per tile, vertex colours
//                                                   from its texture
//   /egoexo/frame        egoexo.Frame               the frame's line of frames.csv, exactly (a
//                                                   replay of the file is the folder's replay)
//   /egoexo/ground_texture egoexo.GroundTexture     each tile's texture (PNG) and uvs, with it
//   /egoexo/tracking     egoexo.Tracking            SLAM's state, when it changes
//   /egoexo/ground_metrics egoexo.GroundMetrics     each ground keyframe's metrics (Eqs. 7-10)
//   /egoexo/telemetry    egoexo.Telemetry           live only: depth, altitude, the world's scale
//                                                   and up, per frame
// Times are the recording's dive clock (t_s) in nanoseconds. Frames: `world` is the scene's (z
// up; metres, or SLAM units where the recording had no scale), `base_link` the vehicle's body
// (x forward, y left, z up), `camera` OpenCV's (x right, y down, z forward).
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "mcap_writer.h"
#include "recording.h"

namespace egoexo::server {

struct McapExportStats {
  uint64_t messages = 0;
  uint64_t bytes = 0;
  int frames = 0, tiles = 0;
};

// The dive's channels on an open writer, message by message: the exporter's and the live
// recorder's (--record-mcap). Messages go out as they are given (give them in time order).
class McapDive {
 public:
  McapDive(McapWriter* writer, const CameraModel& camera);  // adds the schemas and channels
  // A camera frame (its JPEG) with its poses and state; the calibration before the first.
  void Frame(const RecordedFrame& frame, std::string_view jpeg);
  // A ground tile's current state, placed in `world` by T_world_mesh (it replaces the entity
  // of the same id).
  void Tile(double t_s, const std::string& id, const Mesh& mesh, const Isometry3& T_world_mesh);
  void RemoveTile(double t_s, const std::string& id);  // a tile a new SLAM map dropped
  void Metrics(const ground::FrameMetrics& metrics);
  // What the vehicle's telemetry gave the scene at its camera frame (the live recorder only: a
  // recording folder keeps no telemetry of its own).
  void Telemetry(const SceneState& s);
  void Finish();  // the path's last message
  int frames() const { return frames_; }
  int tiles() const { return tiles_written_; }

 private:
  void Put(uint16_t channel, double t_s, const nlohmann::json& message);
  void Path();
  McapWriter* w_;
  CameraModel camera_;
  uint16_t image_, calibration_, tf_, pose_, path_, tiles_, frame_, texture_, tracking_, metrics_,
      telemetry_;
  int frames_ = 0, tiles_written_ = 0, last_state_ = -1;
  nlohmann::json path_poses_ = nlohmann::json::array();
  double path_sent_s_ = -1e9, last_t_s_ = 0;
};

// A tile's name from its packed key (ground::TileKey::Packed): "TX_TY", the stem of its files in
// a recording's ground/ and, as "tile_TX_TY", its MCAP entity id.
std::string TileStem(int64_t key);
std::string TileId(int64_t key);
// The packed key of a tile id ("tile_TX_TY"), or of a recording's tile file stem ("TX_TY").
std::optional<int64_t> TileKeyOf(std::string_view id);

// Writes `recording` to `path` (which must not exist: it is written as `path`.partial and renamed
// when complete, so a failed export leaves no file that looks whole). `progress(done, total)`
// after each camera frame, if given. Nothing on success; else why, naming the file.
std::optional<std::string> ExportMcap(const Recording& recording, const std::string& path,
                                      McapExportStats* stats,
                                      const std::function<void(int, int)>& progress = {});

// RFC 4648 base64 (how Foxglove's JSON encoding carries bytes fields).
std::string Base64(std::string_view bytes);

}  // namespace egoexo::server
