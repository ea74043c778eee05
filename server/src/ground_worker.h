// The ground thread of a scene source (docs/ARCHITECTURE.md "Data flow": mapping -> ground fusion):
// takes keyframes through a bounded drop-oldest queue (a slow fusion never holds the camera back;
// dropped keyframes are counted), fuses them, and keeps the latest GroundSnapshot.
//
// Threading: Push() and Snapshot() from any thread; the fusion runs on the worker's own thread.
#pragma once

#include <atomic>
#include <memory>
#include <thread>

#include "egoexo/common/bounded_queue.h"
#include "egoexo/common/snapshot.h"
#include "egoexo/ground/ground_fusion.h"

namespace egoexo::server {

class GroundWorker {
 public:
  GroundWorker(const ground::GroundOptions& options, ground::ProjectFn project,
               ground::ImageSize image);
  ~GroundWorker();  // stops and joins the thread

  void Start();
  // Drops the oldest waiting keyframe when full; with `wait`, waits for room instead (file
  // input processed as fast as possible: no keyframe lost, results independent of speed).
  void Push(ground::GroundInput input, bool wait = false);
  // Waits until every pushed keyframe is fused (at the end of a file).
  void Flush();
  std::shared_ptr<const ground::GroundSnapshot> Snapshot() const {  // null before the first
    return snapshot_.Get();
  }

 private:
  void Loop();

  ground::GroundFusion fusion_;  // the worker thread only
  BoundedQueue<ground::GroundInput> queue_{2};
  egoexo::Snapshot<ground::GroundSnapshot> snapshot_;  // the fused ground, after each keyframe
  std::atomic<int> in_flight_{0};                      // pushed, not yet fused
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace egoexo::server
