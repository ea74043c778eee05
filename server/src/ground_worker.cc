#include "ground_worker.h"

#include <chrono>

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

void GroundWorker::Push(ground::GroundInput input) { queue_.Push(std::move(input)); }

std::shared_ptr<const ground::GroundSnapshot> GroundWorker::Snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return snapshot_;
}

void GroundWorker::Loop() {
  while (!stop_) {
    std::optional<ground::GroundInput> input = queue_.Pop(std::chrono::milliseconds(200));
    if (!input) continue;
    fusion_.Process(*input);
    std::lock_guard<std::mutex> lock(mutex_);
    snapshot_ = fusion_.Snapshot();
  }
}

}  // namespace egoexo::server
