// What /healthz answers (issue 22: health that means something). A pure function of what the
// network thread knows, so that every answer, the 503 included, is unit-tested without having to
// wedge a real render thread. Any thread may call it.
#pragma once

#include <cstdint>
#include <string>

namespace egoexo::server {

struct HealthInputs {
  double render_s_since_progress = 0;  // since the render loop last turned (0: not started)
  size_t clients = 0;                  // WebSocket sessions
  uint64_t scene_version = 0;
  uint64_t frames_sent = 0;
  std::string input_state = "no_scene";  // the scene's tracking state (proto::ToString)
  double scene_s_since_change = -1;      // -1: no scene yet
};

struct HealthReport {
  unsigned http_status = 200;  // 503 when rendering has stalled
  std::string json;            // one line, newline-terminated
};

// `max_render_stall_s`: a render loop silent longer than this is "stalled" (every view frozen).
HealthReport MakeHealthReport(const HealthInputs& in, double max_render_stall_s);

}  // namespace egoexo::server
