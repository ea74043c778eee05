// The render thread refuses a vehicle pose no view can be drawn from, whatever its source (SLAM
// blowing up, a bad telemetry sample): it keeps serving, without the vehicle, and draws it
// again once the pose is usable (issue 22: a NaN pose used to reach LookAt's CHECK).
#include "render_service.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <thread>

#include "egoexo/pipeline/ingest_steps.h"
#include "egoexo/renderer/procedural_rov.h"
#include "frame_history.h"

namespace egoexo::server {
namespace {

constexpr int kWidth = 96, kHeight = 72;

struct Harness {
  WakeSignal wake;
  SessionTable sessions{&wake};
  Snapshot<SceneState> scene;
  std::unique_ptr<RenderService> service;
  CameraModel camera;

  // `wrap`, when given, wraps the renderer (a test's stand-in that watches or delays it).
  explicit Harness(RenderServiceOptions options = {},
                   std::function<std::unique_ptr<Renderer>(std::unique_ptr<Renderer>)> wrap = {}) {
    camera.K = PinholeIntrinsics::FromHorizontalFov(80, kWidth, kHeight);
    std::string reason;
    auto renderer = CreateRenderer(RendererOptions{}, &reason);
    if (wrap) renderer = wrap(std::move(renderer));
    const auto rov = MakeProceduralRov().mesh;
    const int handle = renderer->AddMesh(rov, Isometry3::Identity(), Renderer::Motion::kMovable);
    service = std::make_unique<RenderService>(
        std::move(renderer), handle, std::make_unique<EobCompositor>(rov, RendererOptions{}),
        camera, &sessions, &scene, &wake, [] {}, options);
  }

  // A scene with the vehicle at `T_world_body` and one buffered camera frame taken from
  // `T_world_cam` (grey), published as version `version`.
  void Publish(uint64_t version, const Isometry3& T_world_body, const Isometry3& T_world_cam) {
    auto s = std::make_shared<SceneState>();
    s->version = version;
    s->T_world_body = T_world_body;
    JpegCodec codec;
    ImageRgb8 grey(kWidth, kHeight);
    std::fill(grey.rgb.begin(), grey.rgb.end(), uint8_t{90});
    pipeline::CameraFrameInfo info;
    info.number = version;
    info.T_world_cam = T_world_cam;
    info.quality = 90;
    s->camera = pipeline::EncodeCameraFrame(codec, grey, info);
    s->history = FrameHistory::Admit(nullptr, s->camera, FrameHistoryOptions{});
    scene.Publish(std::move(s));
    wake.Notify();
  }

  // Starts the service with the vehicle at the origin published and one session; its id.
  uint64_t StartWithOneSession() {
    const uint64_t id = sessions.Add();
    service->Start();
    Publish(1, Isometry3::Identity(), Isometry3::Identity());
    return id;
  }

  // The next frame for `id`, decoded (fails the test after 10 s).
  ImageRgb8 Next(uint64_t id) {
    JpegCodec codec;
    for (int i = 0; i < 1000; ++i) {
      if (auto f = sessions.TakeFrame(id)) {
        auto image = codec.Decode(f->frame->jpeg.data(), f->frame->jpeg.size());
        EXPECT_TRUE(image.ok());
        return image.ok() ? std::move(image).value() : ImageRgb8();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ADD_FAILURE() << "no frame within 10 s";
    return ImageRgb8();
  }
};

proto::View OrbitView320() {
  proto::View v;
  v.width = 320;
  v.height = 240;
  return v;
}

double MeanAbsDifference(const ImageRgb8& a, const ImageRgb8& b) {
  if (a.rgb.size() != b.rgb.size() || a.rgb.empty()) return -1;
  double sum = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) sum += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
  return sum / a.rgb.size();
}

TEST(RenderService, ANonFinitePoseIsRefusedAndTheViewsGoOnWithoutTheVehicle) {
  Harness h;
  // An orbit view and a trailing view of the newest frame (the ROV 1 m ahead of its camera).
  const uint64_t orbit = h.sessions.Add(), eob = h.sessions.Add();
  proto::View o;
  o.seq = 1;
  o.width = kWidth;
  o.height = kHeight;
  o.target_world = std::array<double, 3>{0, 0, 0};
  o.distance_m = 1.2;  // the vehicle fills much of the picture
  proto::View e = o;
  e.mode = proto::ViewMode::kEob;
  e.f = 0;
  // And an orbit around the vehicle itself (no target): from a NaN pose, LookAt's CHECK.
  const uint64_t around = h.sessions.Add();
  proto::View a = o;
  a.target_world.reset();
  h.sessions.SetView(orbit, o, 0);
  h.sessions.SetView(eob, e, 0);
  h.sessions.SetView(around, a, 0);
  h.service->Start();

  Isometry3 body = Isometry3::Identity();  // at the origin
  Isometry3 cam = Isometry3::Identity();   // 1 m behind it, looking along x
  cam.translation() = Eigen::Vector3d(-1, 0, 0);
  cam.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // x_cam = -y, y_cam = -z, z_cam = x
  Isometry3 nan = body;
  nan.translation().x() = NAN;

  h.Publish(1, nan, cam);
  const ImageRgb8 orbit_nan = h.Next(orbit), eob_nan = h.Next(eob);
  EXPECT_FALSE(h.Next(around).rgb.empty());  // around the last usable position
  EXPECT_GE(h.service->stats().refused_poses.load(), 1u);
  h.Publish(2, body, cam);
  const ImageRgb8 orbit_ok = h.Next(orbit), eob_ok = h.Next(eob);
  // With a usable pose the vehicle is drawn, in both views; refused, it was not.
  EXPECT_GT(MeanAbsDifference(orbit_nan, orbit_ok), 1.0);
  EXPECT_GT(MeanAbsDifference(eob_nan, eob_ok), 1.0);
  // The trailing view without the vehicle is the past frame as it was (grey 90).
  double mean = 0;
  for (uint8_t v : eob_nan.rgb) mean += v;
  EXPECT_NEAR(mean / eob_nan.rgb.size(), 90, 3);
  // A past frame whose pose is 1e300 away: the same, the server still serving.
  Isometry3 far = cam;
  far.translation().y() = 1e300;
  h.Publish(3, body, far);
  const ImageRgb8 eob_far = h.Next(eob);
  EXPECT_LT(MeanAbsDifference(eob_far, eob_nan), 1.0);
}

// One scene version for as long as a client likes (a replay paused at its end) and a new camera
// in every view: the frames kept for identical views stay bounded, and each holds about its
// JPEG's size (issue 22's soak: ~700 kept frames of ~0.9 MB each, 650 MB).
TEST(RenderService, FramesKeptForIdenticalViewsAreBoundedAndHoldOnlyTheirBytes) {
  Harness h;
  const uint64_t id = h.StartWithOneSession();
  proto::View v = OrbitView320();
  size_t max_jpeg = 0;
  for (int i = 0; i < 150; ++i) {
    v.seq = static_cast<uint32_t>(i + 1);
    v.yaw_deg = i * 2.0;  // a new camera each time
    h.sessions.SetView(id, v, 0);
    std::optional<OutgoingFrame> f;
    for (int tries = 0; tries < 1000 && !(f && f->seq == v.seq); ++tries) {
      if (auto next = h.sessions.TakeFrame(id))
        f = std::move(next);
      else
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_TRUE(f && f->seq == v.seq) << "no frame for view " << v.seq;
    max_jpeg = std::max(max_jpeg, f->frame->jpeg.size());
    EXPECT_LE(f->frame->jpeg.capacity(), f->frame->jpeg.size() + 64);
  }
  const RenderStats& stats = h.service->stats();
  EXPECT_GE(stats.renders.load(), 150u);
  EXPECT_LE(stats.cached_frames.load(), 64u);
  EXPECT_GT(stats.cached_frames.load(), 0u);
  EXPECT_LE(stats.cached_bytes.load(), 64 * (max_jpeg + 64));
}

TEST(RenderService, AMovingViewMayComeWithFewerPixelsItsStillFrameAtFullResolution) {
  RenderServiceOptions options;
  options.resolution.mode = ResolutionBudgetOptions::Mode::kFixed;  // as if always behind
  options.resolution.fixed_scale = 0.5;
  Harness h(options);
  const uint64_t id = h.StartWithOneSession();
  proto::View v = OrbitView320();
  v.seq = 1;
  std::vector<OutgoingFrame> frames;
  auto take = [&](size_t n) {
    for (int tries = 0; tries < 500 && frames.size() < n; ++tries) {
      if (auto f = h.sessions.TakeFrame(id))
        frames.push_back(std::move(*f));
      else
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  };
  h.sessions.SetView(id, v, 0);  // a single change: its frame at full resolution
  take(1);
  v.seq = 2;
  v.yaw_deg = 10;
  h.sessions.SetView(id, v, 0);  // and another within 0.15 s: the view keeps moving
  take(3);
  ASSERT_EQ(frames.size(), 3u) << "the first change's frame, the moving one and the still one";
  EXPECT_EQ(frames[0].frame->width, 320);
  EXPECT_FALSE(frames[0].frame->flags & proto::kFrameFlagReduced);
  const EncodedFrame& moving = *frames[1].frame;
  EXPECT_EQ(moving.width, 160);
  EXPECT_EQ(moving.height, 120);
  EXPECT_TRUE(moving.flags & proto::kFrameFlagReduced);
  ASSERT_TRUE(moving.camera.has_value());
  EXPECT_NEAR(moving.camera->cx, 80, 1);         // the intrinsics are the small image's
  const EncodedFrame& still = *frames[2].frame;  // 0.15 s after the last change
  EXPECT_EQ(still.width, 320);
  EXPECT_EQ(still.height, 240);
  EXPECT_FALSE(still.flags & proto::kFrameFlagReduced);
  EXPECT_EQ(h.service->stats().reduced_frames.load(), 1u);
}

// Embree underneath; its first RenderUnless waits, once started, until the test lets it go.
class GatedRenderer : public Renderer {
 public:
  explicit GatedRenderer(std::unique_ptr<Renderer> inner) : inner_(std::move(inner)) {}
  int AddMesh(std::shared_ptr<const Mesh> mesh, const Isometry3& T, Motion motion) override {
    return inner_->AddMesh(std::move(mesh), T, motion);
  }
  void SetMeshPose(int handle, const Isometry3& T) override { inner_->SetMeshPose(handle, T); }
  void RemoveMesh(int handle) override { inner_->RemoveMesh(handle); }
  void SetMeshVisible(int handle, bool visible) override {
    inner_->SetMeshVisible(handle, visible);
  }
  void SetShading(const Shading& shading) override { inner_->SetShading(shading); }
  std::optional<float> Intersect(const Eigen::Vector3f& o, const Eigen::Vector3f& d) override {
    return inner_->Intersect(o, d);
  }
  void Render(const RenderCamera& camera, ImageRgb8* out) override { inner_->Render(camera, out); }
  void RenderOver(const RenderCamera& camera, const ImageRgb8& background, float opacity,
                  ImageRgb8* out) override {
    inner_->RenderOver(camera, background, opacity, out);
  }
  bool RenderUnless(const RenderCamera& camera, ImageRgb8* out,
                    const std::function<bool()>& cancelled) override {
    if (!gated_once_.exchange(true)) {
      started_ = true;
      while (!go_) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return inner_->RenderUnless(camera, out, cancelled);
  }
  std::string name() const override { return inner_->name(); }
  std::string device() const override { return inner_->device(); }

  std::atomic<bool> started_{false}, go_{false};

 private:
  std::unique_ptr<Renderer> inner_;
  std::atomic<bool> gated_once_{false};
};

TEST(RenderService, ARenderWhoseViewIsReplacedIsAbandonedAndNeverReachesTheClient) {
  GatedRenderer* gate = nullptr;
  Harness h({}, [&gate](std::unique_ptr<Renderer> inner) {
    auto gated = std::make_unique<GatedRenderer>(std::move(inner));
    gate = gated.get();
    return gated;
  });
  const uint64_t id = h.StartWithOneSession();
  proto::View v = OrbitView320();
  v.seq = 1;
  h.sessions.SetView(id, v, 0);
  for (int i = 0; i < 2000 && !gate->started_; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_TRUE(gate->started_) << "the first render never began";
  v.seq = 2;  // replaced while it renders
  v.yaw_deg = 45;
  h.sessions.SetView(id, v, 0);
  gate->go_ = true;
  std::optional<OutgoingFrame> first;
  for (int i = 0; i < 2000 && !first; ++i) {
    first = h.sessions.TakeFrame(id);
    if (!first) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->seq, 2u) << "the replaced view's frame reached the client";
  EXPECT_EQ(h.service->stats().cancelled_renders.load(), 1u);
}

}  // namespace
}  // namespace egoexo::server
