#include "demo_dive.h"

#include <chrono>
#include <string>

#include "egoexo/common/error.h"
#include "egoexo/common/time.h"
#include "egoexo/pipeline/ingest.h"
#include "egoexo/pipeline/ingest_steps.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/slam/slam_system.h"

namespace egoexo::server {

DemoOptions::DemoOptions() {
  // A 15 fps camera leaves a core for the clients' views on a 2-core machine (rendering a
  // 640x480 camera frame takes ~35 ms on one core; docs/BENCHMARKS.md).
  dive.camera.fps = 15.0;
  dive.render_threads = 1;
}

void DemoOptions::Check() const {
  dive.Check();
  if (!(pose_hz >= 1 && pose_hz <= 120)) {
    throw InputError("demo pose rate must be within [1, 120] Hz, got " + std::to_string(pose_hz));
  }
  if (!(ground_every_s > 0)) throw InputError("ground keyframe interval must be > 0 s");
}

DemoOptions Mounted(DemoOptions options, const SourceOptions& source) {
  options.dive.camera.position_body_m = source.mount.position_body_m;
  options.dive.camera.tilt_down_deg = source.mount.tilt_down_deg;
  options.Check();
  source.Check();
  return options;
}

DemoDive::DemoDive(const DemoOptions& options, const SourceOptions& source,
                   Snapshot<SceneState>* scene, WakeSignal* wake)
    : options_(Mounted(options, source)),
      source_(source),
      sim_(options_.dive),
      scene_(scene),
      wake_(wake) {
  // The camera: the synthetic dive as a live camera; its poses: the truth, with a ground
  // keyframe every ground_every_s, and with --slam our SLAM beside them (its state only).
  frames_ = pipeline::LiveSimulatedFrames(&sim_);
  poses_ = pipeline::TruePosesEvery(&sim_, options_.ground_every_s, source_.ground);
  if (options_.slam) {
    // Live mode: mapping in its own thread never holds the camera back.
    slam::SlamOptions slam_options;
    slam_options.sync_mapping = false;
    poses_ = pipeline::WithSlamAlongside(
        std::move(poses_),
        slam::CalibrationFromCameraModel(sim_.camera(), options_.dive.camera.fps), slam_options);
  }
  if (source_.ground) {
    ground_ =
        std::make_unique<GroundWorker>(source_.ground_options, ground::ProjectorOf(sim_.camera()),
                                       ground::ImageSizeOf(sim_.camera()));
  }
}

DemoDive::~DemoDive() {
  stop_ = true;
  if (pose_thread_.joinable()) pose_thread_.join();
  if (camera_thread_.joinable()) camera_thread_.join();
  ground_.reset();  // joins the ground thread
}

void DemoDive::Start() {
  pose_thread_ = std::thread([this] { PoseLoop(); });
  camera_thread_ = std::thread([this] { CameraLoop(); });
  if (ground_) ground_->Start();
}

void DemoDive::PoseLoop() {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto period = std::chrono::duration<double>(1.0 / options_.pose_hz);
  uint64_t version = 0;
  for (int64_t tick = 0; !stop_; ++tick) {
    const auto due = start + std::chrono::duration_cast<Clock::duration>(period * tick);
    std::this_thread::sleep_until(due);
    auto state = std::make_shared<SceneState>();
    state->version = ++version;
    state->capture_time_ns = WallClockNs();
    state->dive_time_s = std::chrono::duration<double>(due - start).count();
    state->T_world_body = sim_.path().T_world_body(state->dive_time_s);
    // Ground truth from the simulator: the pose is known exactly, and so is the altitude.
    state->tracking_state = proto::SceneTracking::kGroundTruth;
    const Eigen::Vector3d c = (state->T_world_body * sim_.T_body_cam()).translation();
    trajectory_ = ExtendPath(std::move(trajectory_), state->T_world_body.translation());
    state->trajectory = trajectory_;
    {
      std::lock_guard<std::mutex> lock(camera_mutex_);
      state->camera = camera_;
      state->history = history_;
      state->slam = slam_status_;
    }
    if (ground_) state->ground = ground_->Snapshot();
    // Altitude above the latest ground plane (Eq. 10) once there is one, else the truth.
    if (const auto altitude_m = pipeline::AltitudeAboveGround(state->ground.get(), c)) {
      state->altitude_m = *altitude_m;
      state->altitude_source = proto::AltitudeSource::kGround;
    } else {
      state->altitude_m = c.z() - sim_.world().seabed().HeightAt(c.x(), c.y());
      state->altitude_source = proto::AltitudeSource::kSimulator;
    }
    if (observer_) observer_(state);
    scene_->Publish(std::move(state));
    wake_->Notify();
  }
}

void DemoDive::CameraLoop() {
  const CameraModel camera = sim_.camera();
  pipeline::Ingest ingest(frames_.get(), poses_.get(), camera.K.width, camera.K.height,
                          "the simulator's camera");
  JpegCodec jpeg;
  while (!stop_) {
    auto step = ingest.Next();
    if (!step) {
      std::fprintf(stderr, "egoexo-server: %s\n", step.error().message.c_str());
      continue;
    }
    const pipeline::Frame& f = step.value().frame;
    const pipeline::PoseResult& pose = step.value().pose;
    pipeline::CameraFrameInfo info;
    info.number = static_cast<uint64_t>(f.index) + 1;
    info.t_s = f.t_s;
    info.T_world_cam = f.truth->T_world_cam;
    info.quality = source_.camera_quality;
    info.render_ms = f.render_ms;
    std::shared_ptr<const CameraFrame> shared =
        pipeline::EncodeCameraFrame(jpeg, f.truth->image, info);
    // The history is only ever extended here, so building it outside the lock is safe.
    auto history = FrameHistory::Admit(history_, shared, source_.buffer);
    {
      std::lock_guard<std::mutex> lock(camera_mutex_);
      camera_ = std::move(shared);
      history_ = std::move(history);
      if (pose.slam) slam_status_ = pose.slam;
    }
    // A ground keyframe: true points where corners are.
    if (ground_ && pose.ground) ground_->Push(*pose.ground);
  }
}

}  // namespace egoexo::server
