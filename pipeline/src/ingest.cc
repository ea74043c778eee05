#include "egoexo/pipeline/ingest.h"

#include <thread>

namespace egoexo::pipeline {

Ingest::Ingest(FrameSource* frames, PoseSource* poses, int width, int height,
               std::string calib_path, IngestOptions options)
    : frames_(frames),
      poses_(poses),
      width_(width),
      height_(height),
      calib_path_(std::move(calib_path)),
      options_(options) {}

Expected<IngestStep> Ingest::Next() {
  using Clock = std::chrono::steady_clock;
  Expected<Frame> next = frames_->Next();
  if (!next) return next.error();
  IngestStep step;
  step.frame = std::move(next.value());
  try {
    slam::CheckImageSize(step.frame, width_, height_, calib_path_);
  } catch (const InputError& e) {
    return Error{"wrong_size", e.what()};
  }
  if (!start_) {
    start_ = Clock::now();
    first_t_s_ = step.frame.t_s;
  }
  if (options_.realtime) {
    std::this_thread::sleep_until(*start_ +
                                  std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(step.frame.t_s - first_t_s_)));
  }
  // No exception leaves a step: a frame whose posing throws (OpenCV, SLAM, memory) is named and
  // skipped, and the input goes on.
  try {
    step.pose = poses_->Pose(step.frame);
  } catch (const std::exception& e) {
    return Error{"frame_failed", "frame " + step.frame.name + " skipped: " + e.what()};
  }
  return step;
}

}  // namespace egoexo::pipeline
