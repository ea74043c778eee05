#include "render_service.h"

#include <chrono>
#include <cmath>
#include <map>
#include <tuple>

#include "egoexo/common/time.h"

namespace egoexo::server {

RenderCamera OrbitCamera(const proto::View& view, const SceneState& scene) {
  OrbitParams orbit;
  orbit.target_world = view.target_world
                           ? Eigen::Vector3d((*view.target_world)[0], (*view.target_world)[1],
                                             (*view.target_world)[2])
                           : Eigen::Vector3d(scene.T_world_body.translation());
  orbit.yaw_deg = view.yaw_deg;
  orbit.pitch_deg = view.pitch_deg;
  orbit.distance_m = view.distance_m;
  RenderCamera camera;
  camera.T_world_cam = OrbitPose(orbit);
  camera.K = PinholeIntrinsics::FromVerticalFov(view.fov_deg, view.width, view.height);
  return camera;
}

RenderService::RenderService(std::unique_ptr<Renderer> renderer, int rov_handle,
                             SessionTable* sessions, const Snapshot<SceneState>* scene,
                             WakeSignal* wake, std::function<void()> on_frames)
    : renderer_(std::move(renderer)),
      rov_handle_(rov_handle),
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
    const std::shared_ptr<const SceneState> scene = scene_->Get();
    double next_due_s = INFINITY;
    std::vector<RenderJob> jobs;
    if (scene) {
      const ContentVersions versions{scene->version, scene->camera ? scene->camera->number : 0};
      jobs = sessions_->CollectDue(versions, SteadySeconds(), &next_due_s);
    }
    if (!jobs.empty()) {
      RenderBatch(*scene, jobs);
      on_frames_();
      continue;
    }
    // Sleep until something changes or a paced session becomes due (at most 100 ms).
    const double wait_s = std::clamp(next_due_s - SteadySeconds(), 0.0, 0.1);
    wake_->WaitUntil(Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(wait_s)));
  }
}

void RenderService::RenderBatch(const SceneState& scene, const std::vector<RenderJob>& jobs) {
  renderer_->SetMeshPose(rov_handle_, scene.T_world_body);
  // Identical cameras share one render: key on everything that changes the image.
  using Key =
      std::tuple<double, double, double, double, double, double, double, int, int, int, bool>;
  std::map<Key, std::shared_ptr<const EncodedFrame>> done;
  for (const RenderJob& job : jobs) {
    const proto::View& v = job.view;
    if (v.mode == proto::ViewMode::kEgo) {
      // The camera's own JPEG, as it came: no render, no re-encode. CollectDue only offers
      // ego jobs once a camera frame exists.
      sessions_->Deliver(job.session_id, scene.camera->jpeg, v.seq, job.view_received_ns);
      stats_.frames++;
      continue;
    }
    const RenderCamera camera = OrbitCamera(v, scene);
    const Eigen::Vector3d& eye = camera.T_world_cam.translation();
    const Eigen::Vector3d z = camera.T_world_cam.linear().col(2);
    const Key key{eye.x(),   eye.y(), eye.z(),  z.x(),     z.y(),     z.z(),
                  v.fov_deg, v.width, v.height, v.quality, v.show_rov};
    auto it = done.find(key);
    if (it == done.end()) {
      auto frame = std::make_shared<EncodedFrame>();
      const double t0 = SteadySeconds();
      renderer_->SetMeshVisible(rov_handle_, v.show_rov);
      renderer_->Render(camera, &image_);
      const double t1 = SteadySeconds();
      jpeg_.Encode(image_, v.quality, &frame->jpeg);
      const double t2 = SteadySeconds();
      frame->width = v.width;
      frame->height = v.height;
      frame->quality = v.quality;
      frame->render_ms = static_cast<float>((t1 - t0) * 1e3);
      frame->encode_ms = static_cast<float>((t2 - t1) * 1e3);
      frame->scene_version = scene.version;
      frame->capture_time_ns = scene.capture_time_ns;
      frame->mode = v.mode;
      stats_.renders++;
      stats_.render_us += static_cast<uint64_t>((t1 - t0) * 1e6);
      stats_.encode_us += static_cast<uint64_t>((t2 - t1) * 1e6);
      it = done.emplace(key, std::move(frame)).first;
    }
    sessions_->Deliver(job.session_id, it->second, v.seq, job.view_received_ns);
    stats_.frames++;
  }
}

}  // namespace egoexo::server
