// Map points with exact positions, for running the ground pipeline on true poses (tests, the
// `egoexo-ground --poses truth` tool and the demo without SLAM): corners detected in the rendered
// frame (Shi-Tomasi, spread by a minimum distance), each ray-cast into the simulated world. They
// stand where a perfect SLAM's points would: on whatever surface the pixel sees (floor, rocks,
// pipe, cave walls and ceiling).
//
// Threading: uses the simulator's renderer, so the simulator's own thread only.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "egoexo/sim/dive.h"

namespace egoexo::sim {

struct TruePoint {
  Eigen::Vector3d p_world;
  Eigen::Vector2d uv;  // pixel where it was detected
};

struct TruePointOptions {
  int max_points = 800;         // corners per frame (a SLAM keyframe sees ~300-1000 points)
  double min_distance_px = 12;  // between corners
  double quality = 0.005;       // Shi-Tomasi quality level (relative to the strongest corner)
  double max_range_m = 12;      // rays that hit nothing this close see open water: no point
};

std::vector<TruePoint> DetectTruePoints(DiveSimulator& sim, const DiveFrame& frame,
                                        const TruePointOptions& options = {});

}  // namespace egoexo::sim
