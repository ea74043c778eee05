// Recordings started and stopped while the server runs (issue 23: the pilot's or trainer's page
// has a REC button), or from the start with --record DIR. It is the scene source's observer and
// feeds the recorder of the moment every state the source publishes.
//
// Threading: Submit() on the source's publishing thread; Start(), Stop() and Status() on any
// thread (the network thread's), one mutex, none of them waits for the disk: a stopped recorder
// is handed to a closer thread that writes what it had queued.
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "egoexo/common/camera.h"
#include "egoexo/common/error.h"
#include "egoexo/proto/messages.h"
#include "recording.h"
#include "scene_state.h"

namespace egoexo::server {

class RecordingControl {
 public:
  // `recordings_dir`: where recordings started from a page go, each in a new folder named by
  // its UTC start time; empty: pages cannot record. `source` and `camera` go into meta.json.
  RecordingControl(std::string recordings_dir, std::string source, CameraModel camera);
  ~RecordingControl();  // stops, and waits until every recorder has written what it had

  // A published scene state (the source's observer).
  void Submit(const std::shared_ptr<const SceneState>& state);

  // Starts recording into `dir` (empty: a new folder in recordings_dir); `by` says who asked
  // ("pilot Bo", "--record"). Errors: `busy` (already recording), `unsupported` (no
  // recordings_dir), `io_error` (the folder cannot be made or is not empty).
  // `mcap`: an MCAP file written beside the folder (--record-mcap), or empty.
  std::optional<Error> Start(const std::string& dir, const std::string& by,
                             const std::string& mcap = "");
  // Stops the recording (`not_recording` when there is none); its folder, for the log.
  Expected<std::string> Stop();

  bool can_start() const { return !recordings_dir_.empty(); }
  // While recording: its state, counts, time since the start, folder name and who started it.
  std::optional<proto::SceneSummary::Recording> Status() const;

 private:
  // A new folder name in recordings_dir_ for a recording starting now ("20261222-110512",
  // "-2" after it when taken).
  std::string NewFolder() const;

  const std::string recordings_dir_;
  const std::string source_;
  const CameraModel camera_;
  mutable std::mutex mutex_;
  std::unique_ptr<Recorder> recorder_;
  std::string dir_, by_;
  double started_s_ = 0;  // steady clock
  std::vector<std::thread> closers_;
};

}  // namespace egoexo::server
