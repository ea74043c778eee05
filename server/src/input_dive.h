// The scene source for a real dive (issue 9): frames from a video file or an image folder/list
// (slam::ImageSource), tracked by our monocular SLAM, or posed by an external SLAM's TUM
// trajectory (--poses); the camera's own JPEG frames, the EOB buffer, the ground from the SLAM
// keyframes, all published as SceneState snapshots, one per frame, on one ingest thread (plus
// SLAM's mapping thread and the ground thread).
//
// The scene frame (docs/TELEMETRY.md): the SLAM world turned so that z points up along gravity
// (from the vehicle's attitude through the camera mount; without telemetry the body's up) and
// scaled to metres (altimeter, depth, or --map-scale; without them SLAM units), per SLAM map
// (pipeline::SceneWorld). A new SLAM map is a new world frame: the buffer, the trajectory and
// the ground start again with it.
//
// Threading: construct and Start() from one thread; the rest runs on the source's threads.
// Nothing thrown on those threads escapes them: a bad frame or a calibration that does not fit
// stops the input with a message (stderr and the scene's tracking state); the server serves on.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "egoexo/common/snapshot.h"
#include "egoexo/common/wake_signal.h"
#include "egoexo/pipeline/frame_source.h"
#include "egoexo/pipeline/ingest.h"
#include "egoexo/pipeline/pose_source.h"
#include "egoexo/pipeline/scene_world.h"
#include "egoexo/pipeline/telemetry_source.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/sim/dive.h"
#include "egoexo/sim/telemetry.h"
#include "egoexo/slam/calibration.h"
#include "egoexo/slam/image_source.h"
#include "ground_worker.h"
#include "scene_source.h"
#include "scene_state.h"
#include "source_options.h"

namespace egoexo::slam {
class SlamSystem;
class ExternalPoses;
}  // namespace egoexo::slam

namespace egoexo::server {

struct InputOptions {
  std::string images;     // --images DIR|LIST (a folder needs a frame rate: --fps or calib)
  std::string video;      // --video FILE
  std::string gst;        // --gst PIPELINE (live; --bluerov2 fills in the BlueROV2's)
  int camera_index = -1;  // --camera N (live, V4L2)
  std::string calib;      // --calib FILE (ORB-SLAM3 settings or EuRoC sensor.yaml); required
  double fps = 0;         // --fps: frame rate of a bare folder, or to override a video's
  std::string poses;      // --poses TUM: poses from an external SLAM instead of ours
  bool realtime = false;  // --realtime: frames at their timestamps (else as fast as SLAM runs)
  // --map-scale: metres per SLAM unit, overriding the sensors (0: from the telemetry when there
  // is some, else SLAM units).
  double map_scale_m = 0;
  std::string telemetry;                     // --telemetry FILE (.tlog or CSV) | page
  std::optional<double> telemetry_offset_s;  // --telemetry-offset S: telemetry minus frame time
  std::string mavlink;                       // --mavlink udp:ADDR:PORT (live)
  std::string mavlink2rest;                  // --mavlink2rest ws://HOST/PATH (live, BlueOS)
  int mavlink_sysid = 1;                     // --mavlink-sysid N: the vehicle's system id
  pipeline::MetricWorldOptions metric;       // gravity and scale (docs/TELEMETRY.md)
  bool live() const { return !gst.empty() || camera_index >= 0; }
  bool empty() const { return images.empty() && video.empty() && !live(); }
  void Check() const;  // throws InputError
};

class InputDive : public SceneSource {
 public:
  // Opens the calibration, the frames and the poses (throws InputError naming what is wrong).
  // `common` gives the camera mount, the buffer, the JPEG quality and the ground options.
  InputDive(const InputOptions& options, const SourceOptions& common, Snapshot<SceneState>* scene,
            WakeSignal* wake);
  // The synthetic dive through the same pipeline (the demo's default): its live camera, our SLAM,
  // the simulator's telemetry, and the estimate's error against the truth in the scene.
  InputDive(std::unique_ptr<sim::DiveSimulator> sim, const sim::SimTelemetryOptions& telemetry,
            const InputOptions& options, const SourceOptions& common, Snapshot<SceneState>* scene,
            WakeSignal* wake);
  ~InputDive() override;

  void Start() override;
  void SetObserver(Observer observer) override { observer_ = std::move(observer); }
  CameraModel camera() const override;  // the calibration's, for the EOB views
  std::string Describe() const override;
  const char* Kind() const override { return frames_->live() ? "live dive" : "recorded dive"; }
  bool TakesPageTelemetry() const override { return page_telemetry_ != nullptr; }
  std::optional<Error> PushTelemetry(const proto::Telemetry& telemetry) override;
  // A live stream's frames that came, and those SLAM had no time for (dropped, newest wins).
  void AppendStats(std::vector<std::pair<std::string, double>>* stats) const override;

 private:
  slam::ImageSource OpenFiles(const std::string& spec) const;
  void Loop();
  // Buffers and publishes one posed frame in the scene frame.
  void ProcessFrame(const pipeline::IngestStep& step);
  void ProcessGuarded(const pipeline::IngestStep& step);  // ProcessFrame, exceptions caught
  void Publish(proto::SceneTracking tracking_state);
  void OpenPoses();
  // The world moved under what was kept (the buffer, the path): re-express it.
  void Repose(const pipeline::MetricWorld& before);
  void UpdateTruthError(const pipeline::Frame& frame);
  // SLAM left a map: keep what it showed until the new map's world can take it.
  void EndMap(const pipeline::MetricWorld& old_world, bool old_fixed);
  // The new map's world is fixed: place the ended map (and the earlier ones) in it, or drop them.
  void PlaceEndedMap(const pipeline::MetricWorld& world);

  InputOptions options_;
  SourceOptions common_;
  slam::Calibration calib_;
  Isometry3 T_body_cam_;
  std::unique_ptr<pipeline::FrameSource> frames_;  // files or a live stream
  std::unique_ptr<pipeline::PoseSource> poses_;    // our SLAM or an external one
  std::unique_ptr<sim::DiveSimulator> sim_;        // the demo's dive (frames_ renders it)
  std::unique_ptr<sim::SimulatedTelemetry> sim_telemetry_;
  std::unique_ptr<pipeline::TelemetrySource> telemetry_;  // null: no sensors
  pipeline::LatestTelemetry* page_telemetry_ = nullptr;   // telemetry_ with --telemetry page
  std::unique_ptr<pipeline::SceneWorld> world_;           // SLAM poses only
  std::unique_ptr<GroundWorker> ground_;
  Snapshot<SceneState>* scene_;
  WakeSignal* wake_;
  bool paced_ = false;  // realtime or live: nothing waits for mapping or the ground
  // Ingest thread only:
  JpegCodec jpeg_;
  uint64_t version_ = 0;
  double first_t_s_ = NAN;
  double t_s_ = 0;
  uint32_t map_id_ = 0;
  Isometry3 T_world_body_ = Isometry3::Identity();
  std::shared_ptr<const CameraFrame> camera_frame_;
  std::shared_ptr<const FrameHistory> history_;
  std::shared_ptr<const std::vector<std::array<double, 3>>> trajectory_;
  uint64_t trajectory_epoch_ = 0;
  std::shared_ptr<const SlamStatus> slam_status_;
  std::shared_ptr<const SceneMap> map_;  // refreshed at each keyframe, for the observer only
  bool told_scale_ = false;
  // What the pilot saw of earlier maps (docs/TELEMETRY.md "Nothing the pilot saw is wiped").
  struct EndedMap {
    uint32_t map_id = 0;
    std::shared_ptr<const ground::GroundSnapshot> ground;
    std::shared_ptr<const std::vector<std::array<double, 3>>> path;
    Eigen::Vector3d p_last_world = Eigen::Vector3d::Zero();  // camera centre, its world
    std::optional<double> depth_last_m;
    pipeline::MetricWorld world;
  };
  std::optional<EndedMap> ended_;
  bool had_map_ = false;  // a SLAM map gave a pose: a change of map ends one
  std::optional<std::pair<Isometry3, std::optional<double>>> new_first_;  // T_slam_cam, depth
  std::shared_ptr<const PastMaps> past_;
  uint64_t past_version_ = 0;
  Eigen::Vector3d last_p_world_ = Eigen::Vector3d::Zero();
  std::optional<double> last_depth_m_;
  // The demo: SLAM and true camera centres of this map, for the estimate's error.
  std::vector<Eigen::Vector3d> est_slam_, truth_world_;
  std::optional<proto::SceneSummary::EstimateError> truth_error_;
  std::function<void(const std::shared_ptr<const SceneState>&)> observer_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace egoexo::server
