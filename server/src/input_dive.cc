#include "input_dive.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "egoexo/common/error.h"
#include "egoexo/common/time.h"
#include "egoexo/pipeline/ingest_steps.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/slam/evaluation.h"
#include "egoexo/slam/external_poses.h"
#include "egoexo/slam/image_source.h"
#include "egoexo/slam/slam_system.h"
#include "egoexo/telemetry/attitude.h"
#include "mavlink2rest.h"

namespace egoexo::server {
namespace {

ImageRgb8 ToRgb(const cv::Mat& bgr) {
  ImageRgb8 out(bgr.cols, bgr.rows);
  cv::Mat view(bgr.rows, bgr.cols, CV_8UC3, out.rgb.data());
  cv::cvtColor(bgr, view, cv::COLOR_BGR2RGB);
  return out;
}

}  // namespace

void InputOptions::Check() const {
  const int sources = !images.empty() + !video.empty() + !gst.empty() + (camera_index >= 0);
  if (sources > 1)
    throw InputError("give one input: --images, --video, --gst/--bluerov2 or --camera");
  if (empty()) return;
  if (calib.empty()) throw InputError("--images, --video, --gst and --camera need --calib FILE");
  if (!(fps >= 0)) throw InputError("--fps must be >= 0");
  if (!(map_scale_m >= 0) || !std::isfinite(map_scale_m))
    throw InputError("--map-scale must be > 0 (metres per SLAM unit)");
  if (!telemetry.empty() + !mavlink.empty() + !mavlink2rest.empty() > 1) {
    throw InputError(
        "give one telemetry input: --telemetry FILE|page, --mavlink udp:ADDR:PORT or "
        "--mavlink2rest ws://HOST/PATH");
  }
  if (telemetry_offset_s && telemetry.empty())
    throw InputError("--telemetry-offset needs --telemetry FILE");
  if (mavlink_sysid < 0 || mavlink_sysid > 255)
    throw InputError("--mavlink-sysid must be within [0, 255]");
  metric.Check();
}

// A folder's timestamps: --fps if given, else the names when they are timestamps, else the
// calibration's Camera.fps (and a message naming all three when none applies).
slam::ImageSource InputDive::OpenFiles(const std::string& spec) const {
  if (!options_.video.empty()) return slam::ImageSource::OpenVideo(spec, options_.fps);
  if (!std::filesystem::is_directory(spec) || options_.fps > 0)
    return slam::ImageSource::Open(spec, options_.fps);
  try {
    return slam::ImageSource::OpenFolder(spec, 0);
  } catch (const InputError& e) {
    if (!(calib_.fps > 0)) {
      throw InputError(std::string(e.what()) + ": give --fps F, or Camera.fps in '" +
                       options_.calib + "'");
    }
    return slam::ImageSource::OpenFolder(spec, calib_.fps);
  }
}

InputDive::InputDive(const InputOptions& options, const SourceOptions& common,
                     Snapshot<SceneState>* scene, WakeSignal* wake)
    : options_((options.Check(), options)), common_(common), scene_(scene), wake_(wake) {
  calib_ = slam::LoadCalibration(options_.calib);
  if (calib_.model != slam::LensModel::kPinholeRadTan) {
    throw InputError("calibration '" + options_.calib +
                     "' is a fisheye (KannalaBrandt8) model: the server's views need a pinhole "
                     "(radial-tangential) calibration for now");
  }
  common_.Check();
  T_body_cam_ = common_.mount.T_body_cam();
  if (!options_.gst.empty()) {
    frames_ = pipeline::LivePipelineFrames(options_.gst);
  } else if (options_.camera_index >= 0) {
    frames_ = pipeline::LiveCameraFrames(options_.camera_index);
  } else {
    const std::string spec = options_.video.empty() ? options_.images : options_.video;
    if (!std::filesystem::exists(spec)) throw InputError("input '" + spec + "' does not exist");
    frames_ = pipeline::RecordingOrFiles(spec, [&] { return OpenFiles(spec); });
  }
  if (options_.telemetry == "page") {
    auto page = std::make_unique<pipeline::LatestTelemetry>("telemetry from the pilot's page");
    page_telemetry_ = page.get();
    telemetry_ = std::move(page);
  } else if (!options_.telemetry.empty()) {
    telemetry_ = pipeline::FileTelemetry(options_.telemetry, options_.telemetry_offset_s,
                                         static_cast<uint8_t>(options_.mavlink_sysid));
  } else if (!options_.mavlink2rest.empty()) {
    telemetry_ =
        Mavlink2RestTelemetry(options_.mavlink2rest, static_cast<uint8_t>(options_.mavlink_sysid));
  } else if (!options_.mavlink.empty()) {
    telemetry_ = pipeline::MavlinkUdpTelemetry(options_.mavlink,
                                               static_cast<uint8_t>(options_.mavlink_sysid));
  }
  OpenPoses();
}

InputDive::InputDive(std::unique_ptr<sim::DiveSimulator> sim,
                     const sim::SimTelemetryOptions& telemetry, const InputOptions& options,
                     const SourceOptions& common, Snapshot<SceneState>* scene, WakeSignal* wake)
    : options_((options.Check(), options)),
      common_(common),
      sim_(std::move(sim)),
      scene_(scene),
      wake_(wake) {
  calib_ = slam::CalibrationFromCameraModel(sim_->camera(), sim_->options().camera.fps);
  calib_.path = "the simulated camera";
  common_.Check();
  T_body_cam_ = common_.mount.T_body_cam();
  frames_ = pipeline::LiveSimulatedFrames(sim_.get());
  sim_telemetry_ =
      std::make_unique<sim::SimulatedTelemetry>(sim_->world(), sim_->path(), telemetry);
  telemetry_ = pipeline::SimulatorTelemetry(sim_telemetry_.get());
  OpenPoses();
}

void InputDive::OpenPoses() {
  // Files processed as fast as possible wait for mapping and the ground (then the result does
  // not depend on the machine's speed); live and paced sources must not.
  paced_ = options_.realtime || frames_->live();
  pipeline::SceneWorldOptions world;
  world.metric = options_.metric;
  world.manual_scale = options_.map_scale_m;
  world_ = std::make_unique<pipeline::SceneWorld>(world, T_body_cam_, telemetry_.get());
  slam::SlamOptions slam_options;
  slam_options.sync_mapping = !paced_;
  if (!options_.poses.empty()) {
    const double max_dt_s = 0.5 / std::max(1.0, calib_.fps);
    slam::ExternalPoses poses = slam::ExternalPoses::Load(options_.poses);
    // With the ground on, our ORB points are mapped along the external poses for it (issue 25).
    poses_ = common_.ground
                 ? pipeline::ExternalPosesMapped(std::move(poses), options_.poses, max_dt_s, calib_,
                                                 slam_options)
                 : pipeline::ExternalPoseSource(std::move(poses), options_.poses, max_dt_s);
  } else {
    poses_ = pipeline::SlamPoses(calib_, slam_options, common_.ground);
  }
  if (common_.ground) {
    // The paper's ground lengths are in SLAM units: at a manual scale they are worth that many
    // metres, so the same frames give the same planes and tiles whatever --map-scale says.
    ground_ = std::make_unique<GroundWorker>(
        ground::ScaledLengths(common_.ground_options, world_->ground_length_factor()),
        ground::ProjectorOf(camera()), ground::ImageSizeOf(camera()));
  }
  // The buffer's motion threshold likewise.
  common_.buffer.min_translation *= world_->ground_length_factor();
}

InputDive::~InputDive() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  ground_.reset();
}

void InputDive::Start() {
  if (ground_) ground_->Start();
  thread_ = std::thread([this] { Loop(); });
}

CameraModel InputDive::camera() const {
  CameraModel m;
  m.K = calib_.K;
  const auto& d = calib_.distortion;
  if (d.size() >= 4) m.distortion = {d[0], d[1], d[2], d[3], d.size() >= 5 ? d[4] : 0.0};
  return m;
}

std::optional<Error> InputDive::PushTelemetry(const proto::Telemetry& t) {
  // Called on the network thread: LatestTelemetry only stores the values.
  constexpr double kRad = M_PI / 180.0;
  if (t.depth_m) page_telemetry_->Depth(*t.depth_m);
  if (t.roll_deg && t.pitch_deg && t.yaw_deg) {
    page_telemetry_->Attitude(Eigen::Quaterniond(telemetry::R_world_body_FromNedEuler(
        *t.roll_deg * kRad, *t.pitch_deg * kRad, *t.yaw_deg * kRad)));
  }
  if (t.altitude_m) page_telemetry_->Range(*t.altitude_m);
  if (t.altitude_no_echo) page_telemetry_->Range(NAN);
  return std::nullopt;
}

void InputDive::AppendStats(std::vector<std::pair<std::string, double>>* stats) const {
  frames_->AppendStats(stats);
  if (telemetry_) telemetry_->AppendStats(stats);
}

std::string InputDive::Describe() const {
  return frames_->Describe() + ", calibration " + calib_.Describe() + ", " + poses_->Describe() +
         (telemetry_ ? ", " + telemetry_->Describe() : std::string(", no telemetry")) +
         (frames_->live()     ? ", live (frames SLAM has no time for are dropped)"
          : options_.realtime ? ", in real time"
                              : ", as fast as it tracks");
}

void InputDive::Publish(proto::SceneTracking tracking_state) {
  auto state = std::make_shared<SceneState>();
  state->version = ++version_;
  state->capture_time_ns = WallClockNs();
  state->dive_time_s = std::isfinite(first_t_s_) ? t_s_ - first_t_s_ : 0;
  state->T_world_body = T_world_body_;
  state->camera = camera_frame_;
  state->history = history_;
  state->trajectory = trajectory_;
  state->trajectory_epoch = trajectory_epoch_;
  state->tracking_state = tracking_state;
  state->slam = slam_status_;
  state->map = map_;
  if (ground_) state->ground = ground_->Snapshot();
  {
    const pipeline::MetricWorld& w = world_->world();
    proto::SceneSummary::Scale scale;
    scale.value = w.scale.metres_per_unit;
    scale.source = pipeline::ToString(w.scale.source);
    scale.confidence = w.scale.confidence;
    scale.samples = w.scale.samples;
    scale.fixed = world_->fixed();
    scale.stale = world_->stale();
    state->scale = scale;
    state->world_up_source = pipeline::ToString(w.up_source);
    state->heading_north = w.heading_from_compass;
  }
  if (last_depth_m_) state->depth_m = *last_depth_m_;
  state->estimate_error = truth_error_;
  state->past_maps = past_;
  const Eigen::Vector3d c = (T_world_body_ * T_body_cam_).translation();
  if (const auto altitude_m = pipeline::AltitudeAboveGround(state->ground.get(), c, map_id_)) {
    state->altitude_m = *altitude_m;
    state->altitude_source = proto::AltitudeSource::kGround;
    if (!told_scale_ && world_->world().scale.source == pipeline::ScaleSource::kNone &&
        world_->fixed()) {
      // Monocular SLAM has no scale of its own: say what the first plane implies, once.
      told_scale_ = true;
      std::fprintf(stderr,
                   "egoexo-server: first ground plane: the camera is %.3f SLAM units above it "
                   "and nothing gives the scale; give the vehicle's telemetry (--telemetry FILE "
                   "or --mavlink udp:ADDR:PORT), or if it flies at H m pass --map-scale %g*H so "
                   "that the ROV is drawn at its size\n",
                   state->altitude_m, 1.0 / state->altitude_m);
    }
  }
  if (observer_) observer_(state);
  scene_->Publish(std::move(state));
  wake_->Notify();
}

void InputDive::Loop() {
  pipeline::IngestOptions ingest_options;
  ingest_options.realtime = options_.realtime;
  pipeline::Ingest ingest(frames_.get(), poses_.get(), calib_.K.width, calib_.K.height, calib_.path,
                          ingest_options);
  uint64_t unreadable = 0;
  bool signal = true;
  while (!stop_) {
    auto step = ingest.Next();
    if (step) {
      if (!signal) std::fprintf(stderr, "egoexo-server: frames again\n");
      signal = true;
      ProcessGuarded(step.value());
      continue;
    }
    const Error& e = step.error();
    if (e.code == "no_signal") {
      // Nothing for a second: the stream stopped (or has not started). Say so, wait on.
      if (signal) std::fprintf(stderr, "egoexo-server: %s\n", e.message.c_str());
      signal = false;
      Publish(proto::SceneTracking::kNoSignal);
    } else if (e.code == "end") {
      std::fprintf(stderr, "egoexo-server: end of the input (%s)\n", frames_->Describe().c_str());
      if (ground_) ground_->Flush();  // the last keyframes' ground, in the last scene
      Publish(proto::SceneTracking::kEnded);
      return;
    } else if (e.code == "wrong_size") {
      // A calibration for another camera gives silently wrong poses: stop the input, not the
      // server.
      std::fprintf(stderr, "egoexo-server: %s; the input is stopped\n", e.message.c_str());
      Publish(proto::SceneTracking::kInputError);
      return;
    } else if (e.code == "frame_failed") {
      std::fprintf(stderr, "egoexo-server: %s\n", e.message.c_str());
    } else {
      ++unreadable;
      std::fprintf(stderr, "egoexo-server: %s (skipped; %llu so far)\n", e.message.c_str(),
                   static_cast<unsigned long long>(unreadable));
    }
  }
}

void InputDive::ProcessGuarded(const pipeline::IngestStep& step) {
  // No exception leaves the ingest thread: a frame whose scene cannot be made (JPEG, memory) is
  // skipped and named, and the input goes on.
  try {
    ProcessFrame(step);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "egoexo-server: frame %s skipped: %s\n", step.frame.name.c_str(),
                 e.what());
  }
}

void InputDive::Repose(const pipeline::MetricWorld& before) {
  // p_after = s_a R_a p_slam and p_slam = R_bᵀ p_before / s_b.
  const pipeline::MetricWorld& after = world_->world();
  const Eigen::Matrix3d R = after.R_world_slam * before.R_world_slam.transpose();
  const double k = after.scale.metres_per_unit / before.scale.metres_per_unit;
  const auto repose = [&](const Isometry3& T) {
    Isometry3 out = Isometry3::Identity();
    out.linear() = R * T.linear();
    out.translation() = k * (R * T.translation());
    return out;
  };
  history_ = FrameHistory::Reposed(history_, repose);
  if (trajectory_) {
    auto moved = std::make_shared<std::vector<std::array<double, 3>>>();
    for (const auto& p : *trajectory_) {
      const Eigen::Vector3d q = k * (R * Eigen::Vector3d(p[0], p[1], p[2]));
      moved->push_back({q.x(), q.y(), q.z()});
    }
    trajectory_ = std::move(moved);
    ++trajectory_epoch_;
  }
  T_world_body_ = repose(T_world_body_ * T_body_cam_) * T_body_cam_.inverse();
}

void InputDive::EndMap(const pipeline::MetricWorld& old_world, bool old_fixed) {
  if (!old_fixed) {
    ended_.reset();
    past_.reset();
    return;
  }
  EndedMap e;
  e.map_id = map_id_;
  e.ground = ground_ ? ground_->Snapshot() : nullptr;
  e.path = trajectory_;
  e.p_last_world = last_p_world_;
  e.depth_last_m = last_depth_m_;
  e.world = old_world;
  ended_ = std::move(e);
  new_first_.reset();
}

namespace {

// A tile drawn dimmed: the same geometry and texture, its albedo scaled down.
std::shared_ptr<const Mesh> Dimmed(const Mesh& mesh) {
  auto dim = std::make_shared<Mesh>(mesh);
  for (auto& m : dim->materials) m.albedo *= 0.45f;
  return dim;
}

}  // namespace

void InputDive::PlaceEndedMap(const pipeline::MetricWorld& world) {
  EndedMap e = std::move(*ended_);
  ended_.reset();
  if (!new_first_) return;
  const Eigen::Vector3d p_new = world.ToWorld(new_first_->first).translation();
  const auto t = pipeline::PlaceEarlierMap(e.world, e.p_last_world, e.depth_last_m.value_or(NAN),
                                           world, p_new, new_first_->second.value_or(NAN));
  new_first_.reset();
  if (!t) {
    std::fprintf(stderr,
                 "egoexo-server: map %u cannot be placed in map %u (that needs the compass, "
                 "metres and depth on both): its ground and path are no longer shown\n",
                 e.map_id, map_id_);
    past_.reset();
    return;
  }
  auto next = std::make_shared<PastMaps>();
  next->version = ++past_version_;
  const Eigen::Translation3d shift(*t);
  if (past_) {
    for (PastMaps::Map m : past_->maps) {
      m.T_world_ground = shift * m.T_world_ground;
      for (auto& p : m.path) p = {p[0] + t->x(), p[1] + t->y(), p[2] + t->z()};
      next->maps.push_back(std::move(m));
    }
  }
  PastMaps::Map m;
  m.map_id = e.map_id;
  if (e.ground) {
    m.T_world_ground = shift * e.ground->T_world_ground;
    for (const auto& [key, tile] : e.ground->tiles) m.tiles.push_back(Dimmed(*tile.mesh));
  }
  if (e.path) {
    for (const auto& p : *e.path) m.path.push_back({p[0] + t->x(), p[1] + t->y(), p[2] + t->z()});
  }
  std::fprintf(stderr,
               "egoexo-server: map %u placed in map %u by depth and heading (%zu tiles, %zu path "
               "points, shown dimmed)\n",
               e.map_id, map_id_, m.tiles.size(), m.path.size());
  next->maps.push_back(std::move(m));
  past_ = std::move(next);
}

void InputDive::UpdateTruthError(const pipeline::Frame& frame) {
  // The demo knows the truth: how far the estimate is from it, shown to the pilot (never drawn).
  // Scale: the Sim(3) that takes this map's SLAM keyframes onto the true camera centres.
  // Position: the estimated scene path rigidly aligned to the true one, at this frame. Heading:
  // the estimated ROV heading minus the true one (both from north, the compass-aligned world).
  if (est_slam_.size() < 3) return;
  const pipeline::MetricWorld& w = world_->world();
  proto::SceneSummary::EstimateError e;
  const slam::Sim3 sim3 = slam::AlignUmeyama(est_slam_, truth_world_, /*with_scale=*/true);
  e.scale_percent = 100.0 * (w.scale.metres_per_unit / sim3.scale - 1.0);
  std::vector<Eigen::Vector3d> est_world;
  for (const auto& p : est_slam_) est_world.push_back(w.ToWorld(p));
  const slam::Sim3 rigid = slam::AlignUmeyama(est_world, truth_world_, /*with_scale=*/false);
  e.position_m = (rigid.Apply(est_world.back()) - truth_world_.back()).norm();
  const auto heading = [](const Eigen::Matrix3d& R_world_body) {
    return std::atan2(R_world_body(1, 0), R_world_body(0, 0)) * 180.0 / M_PI;
  };
  if (w.heading_from_compass) {
    const double d = heading(T_world_body_.linear()) - heading(frame.truth->T_world_body.linear());
    e.heading_deg = std::remainder(d, 360.0);
  }
  truth_error_ = e;
}

void InputDive::ProcessFrame(const pipeline::IngestStep& step) {
  const pipeline::Frame& frame = step.frame;
  const pipeline::PoseResult& pose = step.pose;
  if (!std::isfinite(first_t_s_)) first_t_s_ = frame.t_s;
  t_s_ = frame.t_s;
  const std::optional<Isometry3>& T_slam_cam = pose.T_world_cam;
  const pipeline::MetricWorld old_world = world_->world();
  const bool old_fixed = world_->fixed();
  pipeline::SceneWorldStep world_step = world_->Observe(frame, pose);
  if (pose.slam) {
    if (pose.map_id != map_id_) {
      if (had_map_) EndMap(old_world, old_fixed);
      // Another map, another world frame: what was buffered in the old one does not apply.
      map_id_ = pose.map_id;
      history_.reset();
      trajectory_.reset();
      ++trajectory_epoch_;
      est_slam_.clear();
      truth_world_.clear();
      truth_error_.reset();
      std::fprintf(stderr, "egoexo-server: SLAM started map %u at t = %.2f s\n", map_id_,
                   frame.t_s);
    }
    slam_status_ = pose.slam;
  }
  if (world_step.world_changed && !world_step.new_map) Repose(world_step.previous);
  const pipeline::MetricWorld& world = world_->world();
  if (ended_ && !new_first_ && T_slam_cam) {
    new_first_ = std::make_pair(
        *T_slam_cam, telemetry_ ? telemetry_->At(frame.t_s).depth_m : std::optional<double>());
  }
  if (world_step.fixed_now && ended_) PlaceEndedMap(world);
  if (pose.map) {  // our SLAM's map, or our points mapped along external poses
    const auto& map = pose.map;
    if (observer_ && pose.keyframe && map->map_id == pose.map_id) {
      auto scene_map = std::make_shared<SceneMap>();
      scene_map->map_id = map->map_id;
      for (const auto& k : map->keyframes)
        scene_map->keyframes.emplace_back(k.t_s, world.ToWorld(k.T_world_cam));
      scene_map->points.reserve(map->points.size());
      for (const auto& p : map->points)
        scene_map->points.push_back({world.ToWorld(p.p_world), p.colour_rgb, p.observations});
      map_ = std::move(scene_map);
    }
  }
  if (ground_) {
    for (auto& input : world_step.ground) ground_->Push(std::move(input), /*wait=*/!paced_);
  }
  const bool has_pose = T_slam_cam.has_value();
  const Isometry3 T_world_cam = has_pose ? world.ToWorld(*T_slam_cam) : Isometry3::Identity();
  if (has_pose) {
    had_map_ = had_map_ || pose.slam != nullptr;
    T_world_body_ = T_world_cam * T_body_cam_.inverse();
    last_p_world_ = T_world_cam.translation();
    if (telemetry_) last_depth_m_ = telemetry_->At(frame.t_s).depth_m;
  }
  if (has_pose && frame.truth && pose.keyframe) {
    est_slam_.push_back(T_slam_cam->translation());
    truth_world_.push_back(frame.truth->T_world_cam.translation());
    UpdateTruthError(frame);
  }

  pipeline::CameraFrameInfo info;
  info.number = static_cast<uint64_t>(frame.index) + 1;
  info.t_s = frame.t_s;
  info.pose_valid = has_pose;
  info.T_world_cam = T_world_cam;
  info.quality = common_.camera_quality;
  camera_frame_ = pipeline::EncodeCameraFrame(jpeg_, ToRgb(frame.image_bgr), info);
  if (has_pose) {
    history_ = FrameHistory::Admit(history_, camera_frame_, common_.buffer);
    trajectory_ = ExtendPath(std::move(trajectory_), T_world_body_.translation());
  }
  Publish(pose.state);
}

}  // namespace egoexo::server
