// Local mapping in its own thread (ORB-SLAM's LocalMapping): for each new keyframe, register
// its observations, cull recent points that tracking rarely finds, triangulate new points with
// covisible keyframes, fuse duplicates with the neighbours, run a local bundle adjustment and
// cull redundant keyframes; then publish an immutable map snapshot.
//
// Locking discipline: only this thread writes keyframe poses, point positions and observations
// (after a map's initialisation), so it reads them without the lock and takes Map::mutex only to
// write; the tracking thread reads them under the lock.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>

#include "egoexo/common/snapshot.h"
#include "egoexo/slam/slam_system.h"
#include "map_types.h"

namespace egoexo::slam::internal {

class LocalMapper {
 public:
  LocalMapper(const PinholeIntrinsics& K, const ScalePyramid& pyramid, const SlamOptions& options);
  ~LocalMapper();  // finishes the keyframe in progress, drops the rest, joins the thread

  // Tracking thread: hands over a new keyframe of `map` (already in map->keyframes).
  void Push(std::shared_ptr<Map> map, KeyFrame* kf);
  bool Idle() const;
  size_t QueueSize() const;
  void InterruptBundleAdjustment() { abort_ba_ = true; }
  void WaitIdle();
  // As WaitIdle(), for at most `timeout_s`; true if mapping is idle.
  bool WaitIdleFor(double timeout_s);
  // Publishes a snapshot of `map` now (after initialisation, before the thread has run).
  void PublishSnapshot(const Map& map);

  std::shared_ptr<const MapSnapshot> LatestSnapshot() const { return snapshot_.Get(); }
  uint64_t bundle_adjustments() const { return ba_runs_; }
  uint64_t keyframes_culled() const { return culled_; }

 private:
  bool IdleOrStopped() const { return (queue_.empty() && !busy_) || stop_; }  // under mutex_
  struct Item {
    std::shared_ptr<Map> map;
    KeyFrame* kf;
  };
  void Run();
  void Process(const Item& item);
  void ProcessNewKeyFrame(Map* map, KeyFrame* kf);
  void CullRecentPoints(Map* map, KeyFrame* kf);
  void CreateNewPoints(Map* map, KeyFrame* kf);
  void SearchInNeighbours(Map* map, KeyFrame* kf);
  void CullKeyFrames(Map* map, KeyFrame* kf);

  const PinholeIntrinsics K_;
  const ScalePyramid pyramid_;
  const SlamOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::condition_variable idle_cv_;
  std::deque<Item> queue_;
  bool busy_ = false;
  bool stop_ = false;
  std::atomic<bool> abort_ba_{false};
  std::atomic<uint64_t> ba_runs_{0}, culled_{0};
  Map* recent_map_ = nullptr;
  std::vector<MapPointPtr> recent_points_;
  egoexo::Snapshot<MapSnapshot> snapshot_;
  std::thread thread_;
};

}  // namespace egoexo::slam::internal
