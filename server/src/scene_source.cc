#include "scene_source.h"

#include <cstdio>

#include "demo_dive.h"
#include "input_dive.h"
#include "options.h"
#include "replay_dive.h"

namespace egoexo::server {

std::unique_ptr<SceneSource> OpenSceneSource(const ServerOptions& options,
                                             Snapshot<SceneState>* scene, WakeSignal* wake) {
  if (!options.replay_dir.empty())
    return std::make_unique<ReplayDive>(options.replay_dir, options.source, scene, wake);
  if (options.demo) {
    std::fprintf(stderr, "building the synthetic dive (seed %u, path %s)...\n",
                 options.demo_options.dive.world.seabed.seed,
                 options.demo_options.dive.path.c_str());
    if (options.demo_options.truth_poses)
      return std::make_unique<DemoDive>(options.demo_options, options.source, scene, wake);
    // The paper's pipeline on the simulated camera, as on a real dive: our SLAM, scale and
    // gravity from the simulated telemetry; the truth only measures the estimate.
    const DemoOptions demo = Mounted(options.demo_options, options.source);
    sim::SimTelemetryOptions telemetry;
    telemetry.seed = demo.dive.world.seabed.seed;
    return std::make_unique<InputDive>(std::make_unique<sim::DiveSimulator>(demo.dive), telemetry,
                                       options.input, options.source, scene, wake);
  }
  return std::make_unique<InputDive>(options.input, options.source, scene, wake);
}

}  // namespace egoexo::server
