// The EOB frame buffer (the paper's pose and image buffer, docs/ARCHITECTURE.md "Data flow"): the
// last `n` camera frames with their poses, admitted only when the camera moved or turned enough
// since the newest one. Immutable: admitting a frame makes a new history that shares the frames
// (shared_ptr), so readers on any thread keep a consistent buffer while the camera thread moves
// on. Frames without a valid pose (tracking lost) are never admitted: the last good ones stay.
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "egoexo/pipeline/camera_frame.h"

namespace egoexo::server {

using pipeline::CameraFrame;
using pipeline::EncodedFrame;

struct FrameHistoryOptions {
  size_t capacity = 100;           // frames kept (paper: n = 100)
  double min_translation = 0.001;  // world units moved since the newest frame (paper: 0.001)
  double min_rotation_deg = 0.1;   // or degrees turned
  void Check() const;              // throws InputError
};

class FrameHistory {
 public:
  // `history` with `frame` admitted (the oldest dropped past capacity), or `history` itself
  // when the frame is too close to the newest one or has no valid pose. Null history = empty.
  static std::shared_ptr<const FrameHistory> Admit(std::shared_ptr<const FrameHistory> history,
                                                   std::shared_ptr<const CameraFrame> frame,
                                                   const FrameHistoryOptions& options);

  // `history` with every frame's pose replaced by `repose(T_world_cam)` (the JPEGs shared): the
  // scene's world moved under it (docs/TELEMETRY.md "One metric world"). Null stays null.
  static std::shared_ptr<const FrameHistory> Reposed(
      const std::shared_ptr<const FrameHistory>& history,
      const std::function<Isometry3(const Isometry3&)>& repose);

  size_t size() const { return frames_.size(); }
  // Every frame, oldest first.
  const std::vector<std::shared_ptr<const CameraFrame>>& frames() const { return frames_; }
  // The frame `f` admissions back (0: the newest), clamped to the oldest; null when empty.
  const CameraFrame* FramesBack(int f) const;
  // The newest frame at least `seconds` older than the newest (else the oldest).
  const CameraFrame* SecondsBack(double seconds) const;
  // The newest frame whose camera is at least `distance` back along the buffered path.
  const CameraFrame* DistanceBack(double distance) const;
  // Bytes held: the JPEGs and the per-frame records.
  size_t bytes() const;

 private:
  std::vector<std::shared_ptr<const CameraFrame>> frames_;  // oldest first
};

}  // namespace egoexo::server
