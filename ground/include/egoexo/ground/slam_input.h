// A SLAM keyframe as ground input: the keyframe's bundle-adjusted pose and the map points it
// sees, from the SLAM's latest map snapshot (egoexo_ground_slam; used by the tool and the
// server).
#pragma once

#include <optional>

#include "egoexo/ground/ground_fusion.h"
#include "egoexo/slam/slam_system.h"

namespace egoexo::ground {

// The keyframe's bundle-adjusted pose and points when the snapshot holds it (offline SLAM), else
// the frame's own pose and tracked points (live SLAM, before its mapping thread inserted it).
// Nothing without a pose or a snapshot of the frame's map.
std::optional<GroundInput> KeyframeInput(const slam::MapSnapshot* map, const slam::FrameResult& r,
                                         const cv::Mat& image_bgr);

}  // namespace egoexo::ground
