#include "ground_worker.h"

#include <chrono>
#include <cstdio>

namespace egoexo::server {

GroundWorker::GroundWorker(const ground::GroundOptions& options, ground::ProjectFn project,
                           ground::ImageSize image)
    : fusion_(options, std::move(project), image) {}

GroundWorker::~GroundWorker() {
  stop_ = true;
  queue_.Close();
  if (thread_.joinable()) thread_.join();
}

void GroundWorker::Start() {
  thread_ = std::thread([this] { Loop(); });
}

void GroundWorker::Push(ground::GroundInput input, bool wait) {
  while (wait && !stop_ && queue_.size() >= 1)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const uint64_t dropped = queue_.dropped();
  ++in_flight_;
  queue_.Push(std::move(input));
  if (queue_.dropped() != dropped) --in_flight_;  // the oldest waiting one made room
}

void GroundWorker::Flush() {
  while (!stop_ && in_flight_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

void GroundWorker::Loop() {
  while (!stop_) {
    std::optional<ground::GroundInput> input = queue_.Pop(std::chrono::milliseconds(200));
    if (!input) continue;
    try {
      fusion_.Process(*input);
    } catch (const std::exception& e) {
      // A bug, not bad input; it must not take the server down (no exception leaves a thread).
      std::fprintf(stderr, "egoexo-server: ground: keyframe %llu skipped: %s\n",
                   static_cast<unsigned long long>(input->frame_index), e.what());
    }
    snapshot_.Publish(fusion_.Snapshot());
    --in_flight_;
  }
}

}  // namespace egoexo::server
