// The scene message (proto/README.md "scene") from a scene snapshot: what the page is told of the
// ROV, the tracking, the ground and the playback, without the trajectory (the network thread
// appends the points each client lacks).
//
// Threading: a pure function; the network thread calls it at the scene rate.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "egoexo/proto/messages.h"
#include "scene_state.h"

namespace egoexo::server {

// `clients`: connected sessions; `stats`: per-stage rates and counts for the "stats" object;
// `clearance_m`: the clearance alarm's altitude (metres above the ground).
proto::SceneSummary SummarizeScene(const SceneState& state, int clients,
                                   std::vector<std::pair<std::string, double>> stats,
                                   double clearance_m = 0.5);

}  // namespace egoexo::server
