// The `--demo` scene source: the synthetic dive (sim/dive.h) on three threads. The pose thread
// publishes the ROV's pose as SceneState snapshots at `pose_hz`; the camera thread takes the
// ingest steps of every source (pipeline::Ingest over the live synthetic camera and the true
// poses, with --slam our SLAM beside them), JPEG-encodes each frame once, and the next snapshot
// carries it; every `ground_every_s` it hands a ground keyframe (a bounded drop-oldest queue) to
// the ground thread, which fuses it and publishes the tiles that the orbit view draws.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <thread>

#include "egoexo/common/snapshot.h"
#include "egoexo/common/wake_signal.h"
#include "egoexo/ground/ground_fusion.h"
#include "egoexo/pipeline/frame_source.h"
#include "egoexo/pipeline/pose_source.h"
#include "egoexo/sim/dive.h"
#include "ground_worker.h"
#include "scene_source.h"
#include "scene_state.h"
#include "source_options.h"

namespace egoexo::slam {
class SlamSystem;
}

namespace egoexo::server {

// The simulator's options; what every source shares (the mount, the buffer, the ground) is in
// SourceOptions.
struct DemoOptions {
  sim::DiveOptions dive;  // world (seed), path, camera, image formation (its mount: SourceOptions)
  double pose_hz = 30.0;  // scene snapshots per second (with the true poses)
  // --poses truth: draw from the simulator's true poses (this class); the default (false) runs the
  // paper's pipeline on the camera, as a real dive does (InputDive on the simulated camera).
  bool truth_poses = false;
  bool slam = false;  // --slam with --poses truth: our SLAM beside the truth, for its state
  // A ground keyframe this often (seconds of dive time), from the true pose and true points at
  // the corners detected in the frame (a perfect SLAM's map; docs/GROUND.md).
  double ground_every_s = 0.5;
  DemoOptions();       // the demo's defaults: 15 fps camera, one render thread
  void Check() const;  // throws InputError
};

// The demo's dive with the vehicle's camera where the source options mount it (checked).
DemoOptions Mounted(DemoOptions options, const SourceOptions& source);

class DemoDive : public SceneSource {
 public:
  // Builds the world (about a second). Publishes into `scene` and pokes `wake` per update.
  DemoDive(const DemoOptions& options, const SourceOptions& source, Snapshot<SceneState>* scene,
           WakeSignal* wake);
  ~DemoDive() override;  // stops the threads

  void Start() override;
  void SetObserver(Observer observer) override { observer_ = std::move(observer); }
  std::string Describe() const override { return "the synthetic demo dive"; }
  const char* Kind() const override { return "demo dive"; }
  const sim::World& world() const { return sim_.world(); }
  CameraModel camera() const override { return sim_.camera(); }

 private:
  void PoseLoop();
  void CameraLoop();

  DemoOptions options_;  // its dive's camera mount is the source's
  SourceOptions source_;
  sim::DiveSimulator sim_;  // used by the camera thread only (it owns a renderer)
  Snapshot<SceneState>* scene_;
  WakeSignal* wake_;
  std::mutex camera_mutex_;
  std::shared_ptr<const CameraFrame> camera_;      // newest camera frame, guarded by camera_mutex_
  std::shared_ptr<const FrameHistory> history_;    // the EOB buffer, guarded by camera_mutex_
  std::unique_ptr<pipeline::FrameSource> frames_;  // camera thread only: the rendered camera
  std::unique_ptr<pipeline::PoseSource> poses_;    // camera thread only: the truth (+ SLAM)
  std::shared_ptr<const SlamStatus> slam_status_;  // guarded by camera_mutex_
  std::shared_ptr<const std::vector<std::array<double, 3>>> trajectory_;  // pose thread only
  std::unique_ptr<GroundWorker> ground_;                                  // null without ground
  std::function<void(const std::shared_ptr<const SceneState>&)> observer_;
  std::atomic<bool> stop_{false};
  std::thread pose_thread_, camera_thread_;
};

}  // namespace egoexo::server
