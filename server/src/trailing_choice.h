// The trailing view's "auto" frame (issue 23: a fixed f shows a blank frame or the vehicle's body
// filling the picture, depending on how it moved): the newest buffered frame from which the whole
// vehicle, at its current pose, is in view at a useful size. Pure geometry: the vehicle's box
// (body frame) projected into each buffered camera (pinhole K; world frame z up).
//
// Threading: free functions; any thread.
#pragma once

#include <Eigen/Geometry>

#include "egoexo/common/camera.h"
#include "egoexo/common/transform.h"
#include "frame_history.h"

namespace egoexo::server {

struct AutoTrailingOptions {
  double margin_fraction = 0.05;      // every box corner this share of the picture inside its edges
  double min_height_fraction = 0.15;  // the box's projected height: at least this of the picture's
  double max_height_fraction = 0.7;   // and at most this (nearer, the vehicle fills the picture)
  void Check() const;                 // throws InputError
};

// The projected box of `box_body` (the vehicle's, body frame, metres) at `T_world_body` in a
// camera at `T_world_cam`: false when a corner is behind the camera. `min_uv`/`max_uv`: pixels.
bool ProjectBox(const Eigen::AlignedBox3d& box_body, const Isometry3& T_world_body,
                const Isometry3& T_world_cam, const PinholeIntrinsics& K, Eigen::Vector2d* min_uv,
                Eigen::Vector2d* max_uv);

// Whether a camera at `T_world_cam` is inside or right beside the vehicle's box at
// `T_world_body` (a corner behind the camera): drawn into that frame, the vehicle would be a
// wall of its own body (issue 23). False when the box is empty (unknown).
bool CameraInsideVehicle(const Eigen::AlignedBox3d& box_body, const Isometry3& T_world_body,
                         const Isometry3& T_world_cam, const PinholeIntrinsics& K);

// The newest frame of `history` in which the box is wholly inside the picture (with the margin)
// and its height within the bounds; null when none is.
const CameraFrame* AutoTrailingFrame(const FrameHistory& history, const Isometry3& T_world_body,
                                     const Eigen::AlignedBox3d& box_body,
                                     const PinholeIntrinsics& K,
                                     const AutoTrailingOptions& options = {});

}  // namespace egoexo::server
