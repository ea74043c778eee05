#include "health.h"

#include <nlohmann/json.hpp>

namespace egoexo::server {

HealthReport MakeHealthReport(const HealthInputs& in, double max_render_stall_s) {
  const bool stalled = in.render_s_since_progress > max_render_stall_s;
  nlohmann::json j = {{"status", stalled ? "stalled" : "ok"},
                      {"clients", in.clients},
                      {"scene_version", in.scene_version},
                      {"frames_sent", in.frames_sent},
                      {"render_s_since_progress", in.render_s_since_progress},
                      // tracking, lost, no_signal, ended, input_error... as the scene has it
                      {"input_state", in.input_state},
                      {"scene_s_since_change", in.scene_s_since_change}};
  if (stalled) {
    j["problem"] = "the render thread has made no progress for " +
                   std::to_string(static_cast<int>(in.render_s_since_progress)) +
                   " s: every view is frozen";
  }
  return {stalled ? 503u : 200u, j.dump() + "\n"};
}

}  // namespace egoexo::server
