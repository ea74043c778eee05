#include "demo_dive.h"

#include <chrono>
#include <opencv2/core.hpp>
#include <string>

#include "egoexo/common/error.h"
#include "egoexo/common/time.h"
#include "egoexo/pipeline/ingest_steps.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/sim/output.h"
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

namespace {

// The demo's dive with the vehicle's camera where the source options mount it.
DemoOptions Mounted(DemoOptions options, const SourceOptions& source) {
  options.dive.camera.position_body_m = source.mount.position_body_m;
  options.dive.camera.tilt_down_deg = source.mount.tilt_down_deg;
  options.Check();
  source.Check();
  return options;
}

}  // namespace

DemoDive::DemoDive(const DemoOptions& options, const SourceOptions& source,
                   Snapshot<SceneState>* scene, WakeSignal* wake)
    : options_(Mounted(options, source)),
      source_(source),
      sim_(options_.dive),
      scene_(scene),
      wake_(wake) {
  if (options_.slam) {
    // Live mode: mapping in its own thread never holds the camera back.
    slam::SlamOptions slam_options;
    slam_options.sync_mapping = false;
    slam_ = std::make_unique<slam::SlamSystem>(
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

void DemoDive::Track(const sim::DiveFrame& f, const cv::Mat& bgr) {
  const slam::FrameResult r = slam_->Track(bgr, f.t_s);
  auto status = pipeline::SlamStatusOf(r, slam_->Map().get());
  std::lock_guard<std::mutex> lock(camera_mutex_);
  slam_status_ = std::move(status);
}

void DemoDive::CameraLoop() {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const double fps = options_.dive.camera.fps;
  JpegCodec jpeg;
  int index = 0;
  double next_ground_s = 0;
  while (!stop_) {
    // Render the frame whose exposure time is now; when rendering falls behind, skip frames
    // (a live camera does not wait either).
    const double now_s = std::chrono::duration<double>(Clock::now() - start).count();
    index = std::max(index, static_cast<int>(now_s * fps));
    const double t0 = SteadySeconds();
    const sim::DiveFrame f = sim_.Render(index);
    pipeline::CameraFrameInfo info;
    info.number = static_cast<uint64_t>(index) + 1;
    info.t_s = f.t_s;
    info.T_world_cam = f.T_world_cam;
    info.quality = source_.camera_quality;
    info.render_ms = static_cast<float>((SteadySeconds() - t0) * 1e3);
    std::shared_ptr<const CameraFrame> shared = pipeline::EncodeCameraFrame(jpeg, f.image, info);
    // The history is only ever extended here, so building it outside the lock is safe.
    auto history = FrameHistory::Admit(history_, shared, source_.buffer);
    {
      std::lock_guard<std::mutex> lock(camera_mutex_);
      camera_ = std::move(shared);
      history_ = std::move(history);
    }
    const bool ground_keyframe = ground_ && f.t_s >= next_ground_s;
    // One BGR copy of the frame for whoever needs it (SLAM every frame, the ground sometimes).
    const cv::Mat bgr = slam_ || ground_keyframe ? sim::ToBgr(f.image) : cv::Mat();
    if (slam_) Track(f, bgr);
    if (ground_keyframe) {
      // A ground keyframe: true points where corners are (the simulator's renderer: this thread).
      next_ground_s = f.t_s + options_.ground_every_s;
      uint64_t first_id = 0;  // ids per keyframe: the ground needs no identity across frames
      ground_->Push(pipeline::TrueGroundInput(sim_, f, bgr, &first_id));
    }
    ++index;
    std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(index / fps)));
  }
}

}  // namespace egoexo::server
