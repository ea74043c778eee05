// Recorded dives (issue 9): the format, the writer (--record DIR) and the reader (--replay DIR).
//
// DIR/meta.json    {"format": "egoexo-recording", "version": 1, "source": ..., "camera": {fx, fy,
//                  cx, cy, width, height, k1, k2, p1, p2, k3}, "created_unix_s": ...}
// DIR/frames.csv   one line per camera frame, appended and flushed as it comes:
//                  number,t_s,pose_valid,tracking_state,file,
//                  cam_tx,cam_ty,cam_tz,cam_qx,cam_qy,cam_qz,cam_qw,   (T_world_cam)
//                  body_tx,body_ty,body_tz,body_qx,body_qy,body_qz,body_qw,  (T_world_body)
//                  altitude_m,altitude_source,   (empty when unknown)
//                  map_id   (our SLAM's map: a new map is a new world frame)
// DIR/frames/NNNNNNNN.jpg  the camera's own JPEG, written before its line
// DIR/trajectory.txt  TUM (t tx ty tz qx qy qz qw) of T_world_cam, frames with a pose
// DIR/ground.csv   the ground metrics per ground keyframe (ground::MetricsCsvRow)
// DIR/ground/TX_TY.ply + TX_TY.png  each fused tile's mesh (world frame) and texture, rewritten
//                  (atomically) when the tile changes
// DIR/ground/appear.csv  "t_s,tx,ty": the frame time at which each tile first appeared (a replay
//                  shows the ground growing as it did)
// DIR/keyframes.txt  TUM of the SLAM keyframes' (bundle-adjusted) T_world_cam, and
// DIR/map.ply      the SLAM map points (x y z, red green blue, observations), both rewritten
//                  (atomically) at most every 2 s while the map changes
//
// World frame and units as the scene's (z up; metres, or SLAM units times --map-scale). A crash
// loses at most the frames not yet written: each line is flushed, so a recording cut off by
// SIGKILL replays up to its last complete line.
//
// Threading: Recorder::Submit from any thread (a bounded queue; the writer thread does the I/O).
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <thread>
#include <vector>

#include "egoexo/common/bounded_queue.h"
#include "egoexo/common/camera.h"
#include "mcap_reader.h"
#include "scene_state.h"

namespace egoexo::server {
class McapWriter;
class McapDive;
struct RecordedFrame;
}  // namespace egoexo::server

namespace egoexo::server {

constexpr int kRecordingVersion = 1;
// The largest camera frame (JPEG file) a recording may hold.
constexpr size_t kMaxRecordedFrameBytes = size_t{32} << 20;

class Recorder {
 public:
  // Creates DIR (it must be empty or new) and writes meta.json; with `mcap_path`, also that MCAP
  // file (it must not exist), the same dive live (mcap_export.h), complete when the recorder is
  // destroyed. Throws InputError.
  Recorder(const std::string& dir, const std::string& source, const CameraModel& camera,
           const std::string& mcap_path = "");
  ~Recorder();  // writes what is queued, then stops

  void Start();
  // A scene state to keep: its camera frame (once per frame number), its map and its ground.
  // States that bring none of those new are not queued (the demo publishes 30 poses a second).
  // From one publishing thread (each scene source has one).
  void Submit(std::shared_ptr<const SceneState> state);
  // Whether it is writing, what it kept and lost, and why it stopped (any thread). A write the
  // disk refuses (full, a file size limit) stops it with one line on stderr and nothing half
  // written; it retries every 5 s and says so once when it resumes (issue 22).
  proto::SceneSummary::Recording Status() const;

 private:
  void Loop();
  void Write(const SceneState& state);
  void WriteFrame(const SceneState& state);  // the camera frame: JPEG, then its lines

  std::string dir_;
  BoundedQueue<std::shared_ptr<const SceneState>> queue_{512};
  // What Submit last let through (the publishing thread only).
  uint64_t submitted_number_ = 0, submitted_ground_ = 0;
  const SceneMap* submitted_map_ = nullptr;
  FILE* frames_csv_ = nullptr;
  FILE* trajectory_ = nullptr;
  FILE* ground_csv_ = nullptr;
  FILE* appear_csv_ = nullptr;
  uint64_t last_number_ = 0;
  uint64_t ground_version_ = 0;
  std::shared_ptr<const SceneMap> map_written_;  // the last map written
  std::shared_ptr<const SceneMap> map_pending_;
  double map_written_s_ = -1e9;
  void WriteMap(const SceneMap& map);
  std::map<int64_t, uint64_t> tile_revisions_;  // written tiles: key -> revision
  // The live MCAP (--record-mcap): writer thread only. A failed write stops it (said once);
  // the folder goes on.
  std::unique_ptr<McapWriter> mcap_;
  std::unique_ptr<McapDive> mcap_dive_;
  std::map<int64_t, uint64_t> mcap_tiles_;  // tiles sent: key -> revision
  // The new camera frame (`frame`, as frames.csv got it) or, null, the state's ground.
  void WriteMcap(const SceneState& state, const RecordedFrame* frame);
  void CloseMcap();
  // Disk trouble (writer thread; Status() reads under the mutex).
  bool Stopped(double now_s);  // stopped and not yet due for a retry: the frame is lost
  void Failed(const std::string& what, int error_number, double now_s);
  void Succeeded();
  mutable std::mutex status_mutex_;
  proto::SceneSummary::Recording status_;
  double retry_at_s_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// One recorded camera frame.
struct RecordedFrame {
  uint64_t number = 0;
  double t_s = 0;
  bool pose_valid = false;
  proto::SceneTracking tracking_state = proto::SceneTracking::kInitializing;
  std::string file;  // relative to the recording
  Isometry3 T_world_cam = Isometry3::Identity();
  Isometry3 T_world_body = Isometry3::Identity();
  double altitude_m = NAN;  // NaN: unknown
  proto::AltitudeSource altitude_source = proto::AltitudeSource::kUnknown;
  uint32_t map_id = 0;
  McapReader::Location mcap_at;  // the frame's message, in a replayed MCAP (Recording::mcap)
};

struct Recording {
  std::string dir;  // the folder, or the MCAP file (then `mcap` reads its frames)
  std::shared_ptr<McapReader> mcap;
  std::string bookmarks_path;  // DIR/bookmarks.json, or FILE.mcap.bookmarks.json
  std::string source;
  CameraModel camera;
  std::vector<RecordedFrame> frames;                     // in time order
  std::shared_ptr<const ground::GroundSnapshot> ground;  // the last state of every tile
  // The same tiles with the frame time at which each first appeared, in that order.
  std::vector<std::pair<double, ground::GroundTileMesh>> ground_by_time;
  // ground.csv: each ground keyframe's metrics (the paper's Eqs. 7-10), in time order, one per
  // keyframe; a replay shows them as they were live (issue 23: they were not replayed).
  std::vector<ground::FrameMetrics> ground_metrics;
  size_t truncated_lines = 0;      // an incomplete last line (a recording cut off) is left out
  std::vector<std::string> notes;  // what a replay should say at start-up (skipped channels...)
};

// Reads DIR, an untrusted input (issue 22). Throws InputError naming the file and the problem:
// no meta.json, another format or version, a camera outside sane limits (sides 16-8192 px,
// fx and fy 1-1e5 px), no frames, a malformed line before the last (a pose that is not finite or
// not a unit quaternion, a file outside DIR or not a regular file, a JPEG over 32 MiB or of
// another size than the camera), a ground tile with a vertex beyond 1e7 m or a texture that
// is not a PNG or states over 4096 px a side (checked before anything is decoded).
Recording ReadRecording(const std::string& dir);

// The checks ReadRecording applies, for other readers of recorded dives (mcap_recording.h).
// A camera from meta.json's "camera" object; throws InputError naming `where`.
CameraModel CameraFromJson(const nlohmann::json& camera, const std::string& where);
// A frame must be a JPEG of the camera's size (throws std::invalid_argument naming `name`).
void CheckFrameJpeg(const uint8_t* jpeg, size_t size, const std::string& name,
                    const PinholeIntrinsics& K);
// A tile's texture from PNG bytes: at most 4096 px a side, checked before decoding (throws
// InputError naming `name`); RGB, with the tile's single textured material, into `mesh`.
void SetTileTexture(const std::string& png, const std::string& name, Mesh* mesh);

}  // namespace egoexo::server
