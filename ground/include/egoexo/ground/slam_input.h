// A SLAM keyframe as ground input: the keyframe's bundle-adjusted pose and the map points it
// sees, from the SLAM's latest map snapshot (egoexo_ground_slam; used by the tool and the
// server).
#pragma once

#include <optional>

#include "egoexo/ground/ground_fusion.h"
#include "egoexo/slam/slam_system.h"

namespace egoexo::ground {

// Nothing when the keyframe is not (or no longer) in the snapshot of its map.
std::optional<GroundInput> KeyframeInput(const slam::MapSnapshot* map, const slam::FrameResult& r,
                                         const cv::Mat& image_bgr);

}  // namespace egoexo::ground
