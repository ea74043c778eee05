#include "frame_history.h"

#include <cmath>
#include <string>

#include "egoexo/common/error.h"

namespace egoexo::server {

void FrameHistoryOptions::Check() const {
  if (capacity < 1 || capacity > 100000) {
    throw InputError("EOB buffer size must be within [1, 100000] frames, got " +
                     std::to_string(capacity));
  }
  if (!(min_translation >= 0) || !(min_rotation_deg >= 0)) {
    throw InputError("EOB buffer thresholds must be >= 0");
  }
}

std::shared_ptr<const FrameHistory> FrameHistory::Admit(std::shared_ptr<const FrameHistory> history,
                                                        std::shared_ptr<const CameraFrame> frame,
                                                        const FrameHistoryOptions& options) {
  if (!frame || !frame->pose_valid || !frame->jpeg) return history;
  if (history && !history->frames_.empty()) {
    const Isometry3& newest = history->frames_.back()->T_world_cam;
    const double moved = (frame->T_world_cam.translation() - newest.translation()).norm();
    const double turned_deg =
        Eigen::AngleAxisd(newest.linear().transpose() * frame->T_world_cam.linear()).angle() *
        180.0 / M_PI;
    if (moved <= options.min_translation && turned_deg <= options.min_rotation_deg) return history;
  }
  auto next = std::make_shared<FrameHistory>();
  if (history) {
    const size_t keep = std::min(history->frames_.size(), options.capacity - 1);
    next->frames_.assign(history->frames_.end() - keep, history->frames_.end());
  }
  next->frames_.push_back(std::move(frame));
  return next;
}

std::shared_ptr<const FrameHistory> FrameHistory::Reposed(
    const std::shared_ptr<const FrameHistory>& history,
    const std::function<Isometry3(const Isometry3&)>& repose) {
  if (!history) return history;
  auto next = std::make_shared<FrameHistory>();
  next->frames_.reserve(history->frames_.size());
  for (const auto& f : history->frames_) {
    auto moved = std::make_shared<CameraFrame>(*f);
    moved->T_world_cam = repose(f->T_world_cam);
    next->frames_.push_back(std::move(moved));
  }
  return next;
}

const CameraFrame* FrameHistory::FramesBack(int f) const {
  if (frames_.empty()) return nullptr;
  const int n = static_cast<int>(frames_.size());
  return frames_[n - 1 - std::clamp(f, 0, n - 1)].get();
}

const CameraFrame* FrameHistory::SecondsBack(double seconds) const {
  if (frames_.empty()) return nullptr;
  const double t = frames_.back()->t_s - seconds;
  for (auto it = frames_.rbegin(); it != frames_.rend(); ++it) {
    if ((*it)->t_s <= t) return it->get();
  }
  return frames_.front().get();
}

const CameraFrame* FrameHistory::DistanceBack(double distance) const {
  if (frames_.empty()) return nullptr;
  double travelled = 0;
  for (size_t i = frames_.size() - 1; i > 0; --i) {
    travelled +=
        (frames_[i]->T_world_cam.translation() - frames_[i - 1]->T_world_cam.translation()).norm();
    if (travelled >= distance) return frames_[i - 1].get();
  }
  return frames_.front().get();
}

size_t FrameHistory::bytes() const {
  size_t total = sizeof(*this) + frames_.capacity() * sizeof(frames_[0]);
  for (const auto& f : frames_)
    total += sizeof(CameraFrame) + sizeof(EncodedFrame) + f->jpeg->jpeg.capacity();
  return total;
}

}  // namespace egoexo::server
