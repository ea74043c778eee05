// The scene source for a recorded dive (--replay DIR, issue 9, or --replay FILE.mcap, issue 25):
// plays the recording's camera frames, poses and tracking states on a dive clock that a pilot or
// trainer controls (play, pause, seek, speed); every client sees the same dive time. The EOB buffer
// is rebuilt from the recorded frames before the current one; the ground shows the recording's
// fused tiles, each from the frame time it first appeared (with its final content).
//
// Threading: Control() from the network thread; the clock runs on the source's own thread.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "bookmarks.h"
#include "egoexo/common/error.h"
#include "egoexo/common/snapshot.h"
#include "egoexo/common/wake_signal.h"
#include "egoexo/proto/messages.h"
#include "recording.h"
#include "scene_source.h"
#include "scene_state.h"
#include "source_options.h"

namespace egoexo::server {

class ReplayDive : public SceneSource {
 public:
  // Reads the recording, a folder or an MCAP file (throws InputError naming what is wrong).
  ReplayDive(const std::string& dir, const SourceOptions& common, Snapshot<SceneState>* scene,
             WakeSignal* wake);
  ~ReplayDive() override;

  void Start() override;
  CameraModel camera() const override { return recording_.camera; }
  std::string Describe() const override;
  const char* Kind() const override { return "replayed dive"; }
  bool HasPlayback() const override { return true; }
  // A playback request (network thread): applied at the next clock tick. An error for a seek
  // outside the recording, a bad bookmark, or one that could not be saved (it is kept until the
  // server stops, and said so).
  std::optional<Error> Control(const proto::Playback& request, const std::string& by) override;

 private:
  // The dive clock after `dt_s` seconds of wall time (playing, speed, seeks since the last tick).
  struct Clock {
    bool playing = false, seeked = false;
    double speed = 1, t_s = 0;
    std::string by, action;
    std::shared_ptr<const PlaybackStatus::Bookmarks> bookmarks;
  };
  // What the loop thread shows now (that thread only).
  struct Shown {
    size_t index = SIZE_MAX;  // the frame (SIZE_MAX: none yet)
    std::shared_ptr<const CameraFrame> camera;
    std::shared_ptr<const FrameHistory> history;
    std::shared_ptr<const std::vector<std::array<double, 3>>> trajectory;
    std::pair<size_t, size_t> trajectory_span;  // of path_, in `trajectory`
    uint64_t trajectory_epoch = 0;              // increased when the path is replaced, not extended
    std::shared_ptr<const ground::GroundSnapshot> ground;
    size_t ground_tiles = 0;
    size_t ground_keyframes = 0;  // of recording_.ground_metrics, shown
    uint64_t ground_version = 0;
  };
  Clock Advance(double dt_s);
  // Frame `index` with its buffer and path (rebuilt after a seek or a long jump).
  void ShowFrame(size_t index, bool seeked, Shown* shown) const;
  // The ground as it had grown by `t_s`; true when it changed.
  bool ShowGround(double t_s, Shown* shown) const;
  void Loop();
  size_t FrameAt(double dive_time_s) const;  // the last frame at or before that time
  std::shared_ptr<const CameraFrame> LoadFrame(size_t index) const;
  mutable bool mcap_failed_ = false;  // a frame could not be read again (said once; loop thread)

  Recording recording_;
  SourceOptions common_;
  Snapshot<SceneState>* scene_;
  WakeSignal* wake_;
  double duration_s_ = 0;
  std::vector<std::pair<size_t, std::array<double, 3>>> path_;  // frame index, ROV position
  size_t MapStart(size_t index) const;  // the first frame of the SLAM map of frame `index`
  std::mutex mutex_;                    // guards the clock below
  bool playing_ = true;
  bool seeked_ = false;  // a seek since the last tick: rebuild the buffer from scratch
  double speed_ = 1.0;
  double t_s_ = 0;           // dive time (seconds since the first frame)
  std::string by_, action_;  // who last used a clock control, and which
  Bookmarks bookmarks_;      // in the recording's folder (bookmarks.json)
  std::shared_ptr<const PlaybackStatus::Bookmarks> bookmarks_shown_;  // bookmarks_, published
  // Publishes bookmarks_ as a new version. Lock held.
  void BookmarksChanged();
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace egoexo::server
