#include "render_service.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <tuple>

#include "egoexo/common/error.h"
#include "egoexo/common/time.h"
#include "egoexo/common/transform.h"
#include "trailing_choice.h"

namespace egoexo::server {

// The frame header's camera (protocol version 2): what a page needs to draw cues registered
// with the picture.
proto::FrameHeader::Camera HeaderCamera(const RenderCamera& camera,
                                        const Eigen::Vector3d& p_world_rov, double altitude_m) {
  proto::FrameHeader::Camera c;
  const Eigen::Vector3d p = camera.T_world_cam.translation();
  const Eigen::Quaterniond q(camera.T_world_cam.linear());
  for (int i = 0; i < 3; ++i) {
    c.p_world_cam[i] = static_cast<float>(p[i]);
    c.p_world_rov[i] = static_cast<float>(p_world_rov[i]);
  }
  const double q_xyzw[4] = {q.x(), q.y(), q.z(), q.w()};
  for (int i = 0; i < 4; ++i) c.q_world_cam_xyzw[i] = static_cast<float>(q_xyzw[i]);
  c.fx = static_cast<float>(camera.K.fx);
  c.fy = static_cast<float>(camera.K.fy);
  c.cx = static_cast<float>(camera.K.cx);
  c.cy = static_cast<float>(camera.K.cy);
  c.altitude_m = static_cast<float>(altitude_m);  // NaN: unknown
  return c;
}

RenderCamera OrbitCamera(const proto::View& view, const Eigen::Vector3d& rov_world) {
  OrbitParams orbit;
  orbit.target_world = view.target_world
                           ? Eigen::Vector3d((*view.target_world)[0], (*view.target_world)[1],
                                             (*view.target_world)[2])
                           : rov_world;
  orbit.yaw_deg = view.yaw_deg;
  orbit.pitch_deg = view.pitch_deg;
  orbit.distance_m = view.distance_m;
  RenderCamera camera;
  camera.T_world_cam = OrbitPose(orbit);
  camera.K = PinholeIntrinsics::FromVerticalFov(view.fov_deg, view.width, view.height);
  return camera;
}

void RenderServiceOptions::Check() const {
  resolution.Check();
  if (!(observer_render_share > 0 && observer_render_share <= 1))
    throw InputError("--observer-render-share must be within (0, 1]");
}

RenderService::RenderService(std::unique_ptr<Renderer> renderer, int rov_handle,
                             std::unique_ptr<EobCompositor> eob, const CameraModel& camera,
                             SessionTable* sessions, const Snapshot<SceneState>* scene,
                             WakeSignal* wake, std::function<void()> on_frames,
                             RenderServiceOptions options)
    : options_(options),
      resolution_(options.resolution),
      renderer_(std::move(renderer)),
      rov_handle_(rov_handle),
      eob_(std::move(eob)),
      camera_(camera),
      sessions_(sessions),
      scene_(scene),
      wake_(wake),
      on_frames_(std::move(on_frames)) {}

RenderService::~RenderService() {
  stop_ = true;
  wake_->Notify();
  if (thread_.joinable()) thread_.join();
}

void RenderService::Start() {
  thread_ = std::thread([this] { Loop(); });
}

void RenderService::Loop() {
  using Clock = std::chrono::steady_clock;
  while (!stop_) {
    stats_.loop_us = static_cast<int64_t>(SteadySeconds() * 1e6);
    const std::shared_ptr<const SceneState> scene = scene_->Get();
    double next_due_s = INFINITY;
    std::vector<RenderJob> jobs;
    if (scene) {
      const uint64_t drawn = scene->DrawnVersion();
      const ContentVersions versions{drawn, scene->camera ? scene->camera->number : 0,
                                     scene->history && scene->history->size() > 0 ? drawn : 0};
      jobs = sessions_->CollectDue(versions, SteadySeconds(), &next_due_s);
    }
    if (!jobs.empty()) {
      const int delivered = RenderBatch(*scene, jobs);
      if (delivered > 0) {
        on_frames_();
        continue;
      }
      // Only observers were due and their render budget is spent: wait for it to refill, not
      // in a busy loop (they are collected again then).
      next_due_s = std::min(next_due_s, SteadySeconds() + 0.02);
    }
    // Sleep until something changes or a paced session becomes due (at most 100 ms).
    const double wait_s = std::clamp(next_due_s - SteadySeconds(), 0.0, 0.1);
    wake_->WaitUntil(Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(wait_s)));
  }
}

bool RenderService::ObserverBudgetLeft(double now_s) {
  // A bucket of render seconds: observers earn `observer_render_share` of each wall-clock second
  // and spend what their renders take; at most 0.1 s is saved up (a burst of a few renders).
  observer_budget_s_ = std::min(
      0.1, observer_budget_s_ + (now_s - observer_budget_at_s_) * options_.observer_render_share);
  observer_budget_at_s_ = now_s;
  return observer_budget_s_ > 0;
}

namespace {

// A scene version's frames are kept for sessions asking for the same camera in a later batch,
// but not without bound: a replay paused at its end keeps one version for as long as it likes,
// and a client sending a new yaw in every view would grow the cache without end (issue 22's
// soak: 700 frames). Emptied when full: the cost is one render again for a shared camera.
constexpr size_t kMaxCachedFrames = 64;  // per kind (orbit, trailing)

// The slot for `key` in `cache`, which is emptied first when `key` is new and it is full.
template <typename Map>
typename Map::mapped_type& CacheSlot(Map* cache, const typename Map::key_type& key) {
  if (cache->size() >= kMaxCachedFrames && !cache->count(key)) cache->clear();
  return (*cache)[key];
}

}  // namespace

int RenderService::RenderBatch(const SceneState& scene, const std::vector<RenderJob>& jobs) {
  // Identical requests share one render and one JPEG, also across batches of the same scene
  // version (a follower whose last frame was still being sent joins a later batch).
  if (scene.DrawnVersion() != cache_version_) {
    orbit_cache_.clear();
    eob_cache_.clear();
    cache_version_ = scene.DrawnVersion();
    // A vehicle pose that no view can be drawn from (NaN, 1e300, not a rotation: SLAM blowing
    // up, a bad telemetry sample) is refused here, whatever its source, and said once: the ROV
    // is hidden and orbits keep the last good target until a usable pose comes (issue 22).
    const bool usable = IsUsablePose(scene.T_world_body);
    if (usable != rov_pose_usable_) {
      std::fprintf(stderr, usable
                               ? "egoexo-server: render: the vehicle's pose is usable again\n"
                               : "egoexo-server: render: the vehicle's pose is not finite or not a "
                                 "rotation; the views show no vehicle until it is\n");
      rov_pose_usable_ = usable;
    }
    if (usable) {
      // Once per drawn scene version, not per batch: moving the ROV re-commits Embree's top level.
      renderer_->SetMeshPose(rov_handle_, scene.T_world_body);
      rov_world_ = scene.T_world_body.translation();
    } else {
      stats_.refused_poses++;
    }
    SyncScene(scene);
  }
  const double batch_start_s = SteadySeconds();
  auto& orbits = orbit_cache_;
  auto& eobs = eob_cache_;
  int delivered = 0;
  for (const RenderJob& job : jobs) {
    const proto::View& v = job.view;
    const bool observer = job.role == proto::Role::kObserver;
    const double job_start_s = SteadySeconds();
    if (!observer) last_priority_render_s_ = job_start_s;
    // The budget binds only while a pilot or trainer is being served (rendered within the last
    // second): alone, observers may have the whole render thread.
    const bool priority_active = job_start_s - last_priority_render_s_ < 1.0;
    if (observer && !ObserverBudgetLeft(job_start_s) && priority_active) {
      sessions_->Postpone(job);
      stats_.observer_postponed++;
      continue;
    }
    std::shared_ptr<const EncodedFrame> frame;
    if (v.mode == proto::ViewMode::kEgo) {
      // The camera's own JPEG, as it came: no render, no re-encode. CollectDue only offers
      // ego jobs once a camera frame exists.
      frame = scene.camera->jpeg;
    } else if (v.mode == proto::ViewMode::kEob) {
      // CollectDue only offers eob jobs once the buffer holds a frame.
      const CameraFrame* ref = v.back_s   ? scene.history->SecondsBack(*v.back_s)
                               : v.back_m ? scene.history->DistanceBack(*v.back_m)
                                          : nullptr;
      if (!ref && v.back_auto) {
        ref = AutoTrailingFrame(*scene.history, scene.T_world_body, rov_box_body_, camera_.K);
      }
      if (!ref) ref = scene.history->FramesBack(v.f.value_or(30));
      auto& slot = CacheSlot(&eobs, EobKey{ref->number, v.quality, v.opacity});
      if (!slot) slot = RenderEob(scene, *ref, v);
      frame = slot;
    } else {
      // A moving view when the thread cannot keep up: fewer pixels, the same picture (the page
      // scales it up); its still frame comes at full resolution (ResolutionBudget).
      proto::View drawn = v;
      const double scale = job.interactive ? resolution_.scale(observer) : 1.0;
      const bool reduced = scale < 0.999;
      if (reduced) {
        drawn.width = std::max(16, static_cast<int>(std::lround(v.width * scale)));
        drawn.height = std::max(16, static_cast<int>(std::lround(v.height * scale)));
      }
      const RenderCamera camera = OrbitCamera(drawn, rov_world_);
      const Eigen::Vector3d& eye = camera.T_world_cam.translation();
      const Eigen::Vector3d z = camera.T_world_cam.linear().col(2);
      auto& slot = CacheSlot(
          &orbits, OrbitKey{eye.x(), eye.y(), eye.z(), z.x(), z.y(), z.z(), v.fov_deg, drawn.width,
                            drawn.height, v.quality, v.show_rov, v.show_points});
      if (!slot) {
        const double t0 = SteadySeconds();
        renderer_->SetMeshVisible(rov_handle_, v.show_rov && rov_pose_usable_);
        ShowPoints(scene, v.show_points);
        // A view replaced while it renders is abandoned between tiles and its session is due
        // again at once with the new one (issue 24: a view arriving during another render
        // waited for it). Not twice in a row for a session, so that one that changes its view
        // faster than a render still gets frames.
        const bool may_cancel = !cancelled_last_.count(job.session_id);
        if (may_cancel && !renderer_->RenderUnless(
                              camera, &image_, [this, &job] { return sessions_->Replaced(job); })) {
          if (cancelled_last_.size() > 1024) cancelled_last_.clear();  // sessions that left
          cancelled_last_.insert(job.session_id);
          stats_.cancelled_renders++;
          sessions_->Postpone(job);
          if (observer)  // the time was spent all the same
            observer_budget_s_ =
                std::max(-0.1, observer_budget_s_ - (SteadySeconds() - job_start_s));
          continue;
        }
        if (!may_cancel) renderer_->Render(camera, &image_);
        cancelled_last_.erase(job.session_id);
        auto encoded = Encode(scene, v, SteadySeconds() - t0);
        encoded->camera = HeaderCamera(camera, rov_world_, scene.altitude_m);
        if (reduced) encoded->flags |= proto::kFrameFlagReduced;
        slot = std::move(encoded);
      }
      frame = slot;
    }
    if (frame->flags & proto::kFrameFlagReduced) stats_.reduced_frames++;
    sessions_->Deliver(job.session_id, std::move(frame), v.seq, job.view_received_ns);
    stats_.frames++;
    ++delivered;
    // A shared render costs ~0. The debt is bounded as the savings are: observers alone for an
    // hour must not owe the pilot's next minutes.
    if (observer)
      observer_budget_s_ = std::max(-0.1, observer_budget_s_ - (SteadySeconds() - job_start_s));
  }
  UpdateCacheStats();  // once per batch, not per frame
  const double batch_end_s = SteadySeconds();
  resolution_.AddWork(batch_end_s, batch_end_s - batch_start_s);
  resolution_.Update(batch_end_s);
  stats_.load_permille = static_cast<int>(std::lround(resolution_.load() * 1000));
  stats_.observer_scale_permille = static_cast<int>(std::lround(resolution_.scale(true) * 1000));
  stats_.priority_scale_permille = static_cast<int>(std::lround(resolution_.scale(false) * 1000));
  return delivered;
}

void RenderService::ShowPoints(const SceneState& scene, bool show) {
  // The map points change with every ground keyframe but are drawn only on request: the mesh
  // is brought into the renderer (a BVH build) when a view asks for it, not per keyframe.
  const std::shared_ptr<const Mesh> wanted = scene.ground ? scene.ground->points_mesh : nullptr;
  if (show && wanted && wanted != points_mesh_) {
    if (points_handle_ >= 0) renderer_->RemoveMesh(points_handle_);
    points_handle_ = renderer_->AddMesh(wanted, Isometry3::Identity(), Renderer::Motion::kMovable);
    points_mesh_ = wanted;
  }
  if (points_handle_ >= 0) renderer_->SetMeshVisible(points_handle_, show);
}

void RenderService::UpdateCacheStats() {
  uint64_t bytes = 0;
  for (const auto& [key, frame] : orbit_cache_) bytes += frame ? frame->jpeg.capacity() : 0;
  for (const auto& [key, frame] : eob_cache_) bytes += frame ? frame->jpeg.capacity() : 0;
  stats_.cached_frames = orbit_cache_.size() + eob_cache_.size();
  stats_.cached_bytes = bytes;
}

void RenderService::SyncScene(const SceneState& scene) {
  // Ground: only tiles whose revision changed are replaced (each is its own instance, so adding
  // or removing one rebuilds only the small top level).
  if (scene.ground && scene.ground->version != ground_version_) {
    ground_version_ = scene.ground->version;
    const auto& tiles = scene.ground->tiles;
    for (auto it = tile_handles_.begin(); it != tile_handles_.end();) {
      const auto now = tiles.find(it->first);
      if (now == tiles.end() || now->second.revision != it->second.first) {
        renderer_->RemoveMesh(it->second.second);
        it = tile_handles_.erase(it);
      } else {
        ++it;
      }
    }
    for (const auto& [key, tile] : tiles) {
      if (tile_handles_.count(key)) continue;
      const int handle =
          renderer_->AddMesh(tile.mesh, scene.ground->T_world_ground, Renderer::Motion::kMovable);
      tile_handles_[key] = {tile.revision, handle};
    }
  }
  // Earlier SLAM maps (dimmed tiles and their paths), replaced whole when they change.
  const uint64_t past_version = scene.past_maps ? scene.past_maps->version : 0;
  if (past_version != past_version_) {
    past_version_ = past_version;
    for (int handle : past_handles_) renderer_->RemoveMesh(handle);
    past_handles_.clear();
    if (scene.past_maps) {
      Material line;
      line.albedo = {0.45f, 0.35f, 0.25f};
      line.emission = 0.5f;
      for (const auto& m : scene.past_maps->maps) {
        for (const auto& tile : m.tiles)
          past_handles_.push_back(
              renderer_->AddMesh(tile, m.T_world_ground, Renderer::Motion::kMovable));
        if (m.path.size() < 2) continue;
        std::vector<Eigen::Vector3f> points;
        for (const auto& p : m.path)
          points.emplace_back(static_cast<float>(p[0]), static_cast<float>(p[1]),
                              static_cast<float>(p[2]));
        past_handles_.push_back(
            renderer_->AddMesh(std::make_shared<const Mesh>(MakeTube(points, 0.012f, 6, line)),
                               Isometry3::Identity(), Renderer::Motion::kMovable));
      }
    }
  }
  // The trajectory, rebuilt every half metre travelled (points come every 0.1 m).
  // A shorter path is another one (a replay seeking back, a new SLAM map): redraw it at once. A
  // paused replay shows its path exactly (what it shows must not depend on the frames before).
  const bool paused = scene.playback && !scene.playback->playing;
  if (scene.trajectory && scene.trajectory->size() >= 2 &&
      (scene.trajectory->size() >= trajectory_points_ + 5 ||
       scene.trajectory->size() < trajectory_points_ ||
       (paused && scene.trajectory->size() != trajectory_points_))) {
    trajectory_points_ = scene.trajectory->size();
    std::vector<Eigen::Vector3f> points;
    points.reserve(trajectory_points_);
    for (const auto& p : *scene.trajectory)
      points.emplace_back(static_cast<float>(p[0]), static_cast<float>(p[1]),
                          static_cast<float>(p[2]));
    Material line;
    line.albedo = {1.0f, 0.55f, 0.1f};
    line.emission = 0.9f;  // self-lit: visible in the dark water
    if (trajectory_handle_ >= 0) renderer_->RemoveMesh(trajectory_handle_);
    trajectory_handle_ =
        renderer_->AddMesh(std::make_shared<const Mesh>(MakeTube(points, 0.015f, 6, line)),
                           Isometry3::Identity(), Renderer::Motion::kMovable);
  }
}

std::shared_ptr<const EncodedFrame> RenderService::RenderEob(const SceneState& scene,
                                                             const CameraFrame& ref,
                                                             const proto::View& v) {
  const double t0 = SteadySeconds();
  const ImageRgb8* past = DecodeCached(ref);
  bool hidden = false;
  if (!past) {
    // A frame that does not decode to the camera's size (a recording's file changed after it
    // was checked; our own JPEG: a bug): a blank picture, not a server taken down.
    image_ = ImageRgb8(camera_.K.width, camera_.K.height);
  } else if (!rov_pose_usable_ || !IsUsablePose(ref.T_world_cam)) {
    image_ = *past;  // the past frame as it was: no vehicle drawn from a pose that is not one
  } else if (CameraInsideVehicle(rov_box_body_, scene.T_world_body, ref.T_world_cam, camera_.K)) {
    image_ = *past;  // not far enough back yet: the vehicle would be a wall of its own body
    hidden = true;
  } else {
    eob_->Compose(*past, camera_, ref.T_world_cam, scene.T_world_body,
                  static_cast<float>(v.opacity), &image_);
  }
  auto encoded = Encode(scene, v, SteadySeconds() - t0);
  if (hidden) encoded->flags |= proto::kFrameFlagVehicleHidden;
  // The past camera: the page keeps the vehicle it drew clear of its controls.
  if (past && rov_pose_usable_ && IsUsablePose(ref.T_world_cam)) {
    RenderCamera past_camera;
    past_camera.T_world_cam = ref.T_world_cam;
    past_camera.K = camera_.K;
    encoded->camera = HeaderCamera(past_camera, scene.T_world_body.translation(), scene.altitude_m);
  }
  return encoded;
}

const ImageRgb8* RenderService::DecodeCached(const CameraFrame& frame) {
  for (const auto& [number, image] : decoded_) {
    if (number == frame.number) return &image;
  }
  auto decoded = jpeg_.Decode(frame.jpeg->jpeg.data(), frame.jpeg->jpeg.size());
  if (!decoded.ok() || decoded->width != camera_.K.width || decoded->height != camera_.K.height)
    return nullptr;
  if (decoded_.size() >= 4) decoded_.pop_front();  // a slider being dragged: a few in use
  decoded_.emplace_back(frame.number, std::move(decoded).value());
  return &decoded_.back().second;
}

std::shared_ptr<EncodedFrame> RenderService::Encode(const SceneState& scene, const proto::View& v,
                                                    double render_s) {
  auto frame = std::make_shared<EncodedFrame>();
  const double t0 = SteadySeconds();
  jpeg_.Encode(image_, v.quality, &frame->jpeg);
  const double encode_s = SteadySeconds() - t0;
  frame->width = image_.width;
  frame->height = image_.height;
  frame->quality = v.quality;
  frame->render_ms = static_cast<float>(render_s * 1e3);
  frame->encode_ms = static_cast<float>(encode_s * 1e3);
  frame->scene_version = scene.version;
  frame->capture_time_ns = scene.capture_time_ns;
  frame->mode = v.mode;
  stats_.renders++;
  stats_.render_us += static_cast<uint64_t>(render_s * 1e6);
  stats_.encode_us += static_cast<uint64_t>(encode_s * 1e6);
  return frame;
}

}  // namespace egoexo::server
