// The render thread: turns due sessions' views into JPEG frames (docs/ARCHITECTURE.md "Data flow").
// Sessions that ask for the same camera of the same drawn scene version share one render and one
// JPEG.
#pragma once

#include <atomic>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <thread>
#include <tuple>

#include "egoexo/common/snapshot.h"
#include "egoexo/common/wake_signal.h"
#include "egoexo/renderer/eob.h"
#include "egoexo/renderer/jpeg.h"
#include "egoexo/renderer/renderer.h"
#include "resolution_budget.h"
#include "scene_state.h"
#include "session_table.h"

namespace egoexo::server {

struct RenderStats {
  std::atomic<uint64_t> renders{0};        // distinct images rendered
  std::atomic<uint64_t> frames{0};         // frames delivered to sessions (shared ones count each)
  std::atomic<uint64_t> render_us{0};      // total time rendering
  std::atomic<uint64_t> encode_us{0};      // total time encoding
  std::atomic<uint64_t> refused_poses{0};  // drawn scene versions whose vehicle pose was unusable
  std::atomic<uint64_t> observer_postponed{0};  // observer jobs deferred: their budget was spent
  std::atomic<uint64_t> cached_frames{0};       // frames kept for identical views (bounded)
  std::atomic<uint64_t> cached_bytes{0};        // the memory their JPEGs hold (capacity)
  // Dynamic resolution: each side's scale of moving orbit views (per mille) for observers and
  // for pilot and trainer, the render thread's busy share (per mille), and frames sent reduced.
  std::atomic<int> observer_scale_permille{1000}, priority_scale_permille{1000};
  std::atomic<int> load_permille{0};
  std::atomic<uint64_t> reduced_frames{0};
  std::atomic<uint64_t> cancelled_renders{0};  // abandoned: the view was replaced meanwhile
  // Steady clock (µs) of the render loop's last turn: it turns at least every 100 ms when idle,
  // so an old value means a render is stuck (/healthz says so).
  std::atomic<int64_t> loop_us{0};
};

struct RenderServiceOptions {
  // While a pilot or trainer is being served, observers' renders may take at most this share of
  // the render thread's time (issue 22: sixteen observers with distinct views took the pilot from
  // 30 to 0.6 fps). Pilot and trainer views are rendered first and are not counted; without
  // them, observers may take it all. 1 = no limit.
  double observer_render_share = 0.5;
  ResolutionBudgetOptions
      resolution;      // dynamic resolution of moving orbit views (--interactive-scale)
  void Check() const;  // throws InputError
};

class RenderService {
 public:
  // `renderer` must already hold the static scene; `rov_handle` is the ROV mesh in it.
  // `on_frames` runs on the render thread after each batch (wakes the network thread).
  // `eob` draws the ROV into the past frames of `camera` (the ROV camera's model).
  RenderService(std::unique_ptr<Renderer> renderer, int rov_handle,
                std::unique_ptr<EobCompositor> eob, const CameraModel& camera,
                SessionTable* sessions, const Snapshot<SceneState>* scene, WakeSignal* wake,
                std::function<void()> on_frames, RenderServiceOptions options = {});
  ~RenderService();  // stops and joins the thread

  // The vehicle's bounding box (body frame, metres), for the trailing view's "auto" frame
  // (trailing_choice.h). Before Start(); without one "auto" is f = 30.
  void SetVehicleBox(const Eigen::AlignedBox3d& box_body) { rov_box_body_ = box_body; }
  void Start();
  const RenderStats& stats() const { return stats_; }

 private:
  void Loop();
  // Once per drawn scene version (SceneState::DrawnVersion): the ground tiles that changed and the
  // trajectory line.
  void SyncScene(const SceneState& scene);
  void ShowPoints(const SceneState& scene, bool show);  // before an orbit render
  // Renders and delivers `jobs` (observers' only while their budget lasts; the others are
  // postponed). Returns the frames delivered.
  int RenderBatch(const SceneState& scene, const std::vector<RenderJob>& jobs);
  bool ObserverBudgetLeft(double now_s);  // refills the bucket to now_s first
  void UpdateCacheStats();                // stats_.cached_frames and cached_bytes
  std::shared_ptr<const EncodedFrame> RenderEob(const SceneState& scene, const CameraFrame& ref,
                                                const proto::View& v);
  // image_ as a JPEG frame for `v`, with its timings.
  std::shared_ptr<EncodedFrame> Encode(const SceneState& scene, const proto::View& v,
                                       double render_s);
  const ImageRgb8* DecodeCached(const CameraFrame& frame);  // null if it does not decode

  RenderServiceOptions options_;
  ResolutionBudget resolution_;
  std::set<uint64_t> cancelled_last_;  // sessions whose last render was abandoned
  double observer_budget_s_ = 0.1, observer_budget_at_s_ = 0;  // render seconds; steady clock
  double last_priority_render_s_ = -1e9;  // steady clock of the last pilot or trainer job
  std::unique_ptr<Renderer> renderer_;
  int rov_handle_;
  std::unique_ptr<EobCompositor> eob_;
  CameraModel camera_;
  Eigen::AlignedBox3d rov_box_body_;                    // empty: unknown
  std::deque<std::pair<uint64_t, ImageRgb8>> decoded_;  // recent past frames, by number
  // Frames of the current drawn scene version, keyed on everything that changes them.
  using OrbitKey =
      std::tuple<double, double, double, double, double, double, double, int, int, int, bool, bool>;
  using EobKey = std::tuple<uint64_t, int, double>;  // reference frame, quality, opacity
  std::map<OrbitKey, std::shared_ptr<const EncodedFrame>> orbit_cache_;
  std::map<EobKey, std::shared_ptr<const EncodedFrame>> eob_cache_;
  uint64_t cache_version_ = 0;
  // Ground tiles in the renderer: tile key -> (revision, mesh handle).
  std::map<int64_t, std::pair<uint64_t, int>> tile_handles_;
  uint64_t ground_version_ = 0;
  int trajectory_handle_ = -1;               // the travelled path as a thin tube (-1: none yet)
  uint64_t past_version_ = 0;                // of the earlier maps drawn
  std::vector<int> past_handles_;            // their tiles and paths
  int points_handle_ = -1;                   // the sparse map points (-1: none yet)
  std::shared_ptr<const Mesh> points_mesh_;  // the one points_handle_ holds
  size_t trajectory_points_ = 0;
  SessionTable* sessions_;
  const Snapshot<SceneState>* scene_;
  WakeSignal* wake_;
  std::function<void()> on_frames_;
  JpegCodec jpeg_;
  ImageRgb8 image_;
  bool rov_pose_usable_ = true;                          // the drawn scene's T_world_body
  Eigen::Vector3d rov_world_ = Eigen::Vector3d::Zero();  // its last usable position (orbit target)
  RenderStats stats_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// The orbit camera of a view: around its target, or around the ROV when it names none.
RenderCamera OrbitCamera(const proto::View& view, const Eigen::Vector3d& rov_world);

}  // namespace egoexo::server
