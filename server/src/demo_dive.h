// The `--demo` scene source: the synthetic seabed and a ROV flying a lawnmower survey over it,
// published as SceneState snapshots at a fixed rate on its own thread.
#pragma once

#include <atomic>
#include <memory>
#include <thread>

#include "egoexo/common/snapshot.h"
#include "egoexo/common/wake_signal.h"
#include "egoexo/sim/path.h"
#include "egoexo/sim/seabed.h"
#include "scene_state.h"

namespace egoexo::server {

struct DemoOptions {
  sim::SeabedOptions seabed;  // the world (deterministic from its seed)
  sim::SurveyOptions survey;  // the ROV's path
  double update_hz = 30.0;    // scene snapshots per second (a 30 fps camera)
  void Check() const;         // throws InputError
};

class DemoDive {
 public:
  // Builds the world (about a second). Publishes into `scene` and pokes `wake` per update.
  DemoDive(const DemoOptions& options, Snapshot<SceneState>* scene, WakeSignal* wake);
  ~DemoDive();  // stops the thread

  void Start();
  const sim::Seabed& seabed() const { return seabed_; }

 private:
  void Loop();

  DemoOptions options_;
  sim::Seabed seabed_;
  sim::LawnmowerSurvey survey_;
  Snapshot<SceneState>* scene_;
  WakeSignal* wake_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace egoexo::server
