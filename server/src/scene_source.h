// The seam between the ingest half and the serving half (docs/ARCHITECTURE.md "Data flow"): every
// scene source, the synthetic demo dive, a file or live input and a replayed recording, publishes
// immutable SceneState snapshots and is driven through this one interface.
//
// Threading: construct, set the observer and Start() from one thread (RunServer's); Control()
// from the network thread; AppendStats() from the network thread (it reads atomics only). The
// sources' own threads publish.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "egoexo/common/camera.h"
#include "egoexo/common/error.h"
#include "egoexo/common/snapshot.h"
#include "egoexo/common/wake_signal.h"
#include "egoexo/proto/messages.h"
#include "scene_state.h"

namespace egoexo::server {

struct ServerOptions;

class SceneSource {
 public:
  using Observer = std::function<void(const std::shared_ptr<const SceneState>&)>;
  virtual ~SceneSource() = default;

  virtual void Start() = 0;
  virtual CameraModel camera() const = 0;  // of the camera frames (the EOB views need it)
  virtual std::string Describe() const = 0;
  // What the server is serving, for its start-up line: "demo dive", "live dive", ...
  virtual const char* Kind() const = 0;
  // Called with every newly published state (the recorder), on the publishing thread. A source
  // that only plays back what was recorded publishes nothing new and ignores it.
  virtual void SetObserver(Observer observer) { (void)observer; }
  // Playback control: only sources with a dive clock (replays) have it.
  virtual bool HasPlayback() const { return false; }
  // `by` names who asked ("trainer Ana"), for every client to see.
  virtual std::optional<Error> Control(const proto::Playback& request, const std::string& by) {
    (void)request;
    (void)by;
    return Error{"unsupported", "this dive has no playback control"};
  }
  // The pilot page's telemetry (--telemetry page): only sources that take it.
  virtual bool TakesPageTelemetry() const { return false; }
  virtual std::optional<Error> PushTelemetry(const proto::Telemetry& telemetry) {
    (void)telemetry;
    return Error{"unsupported", "this dive takes no telemetry from the page"};
  }
  // The source's own counters for the scene message's "stats" (e.g. a live stream's drops).
  virtual void AppendStats(std::vector<std::pair<std::string, double>>* stats) const {
    (void)stats;
  }
};

// The source the options ask for: --replay DIR, an input (--images, --video, --gst, --camera), or
// the demo. Throws InputError naming what is wrong with the input.
std::unique_ptr<SceneSource> OpenSceneSource(const ServerOptions& options,
                                             Snapshot<SceneState>* scene, WakeSignal* wake);

}  // namespace egoexo::server
