// Where camera frames come from (docs/ARCHITECTURE.md "Data flow", first column): the synthetic
// dive, an image folder or list or a video file, or a live stream (GStreamer, V4L2, a
// BlueROV2). Each gives timestamped BGR frames through one interface, so the ingest loop, the
// server's input and the command-line tools do not ask which they have.
//
// Threading: one consumer thread calls Next(); AppendStats() may be called from any thread (it
// reads atomics only).
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/sim/dive.h"
#include "egoexo/slam/image_source.h"

namespace egoexo::pipeline {

// A frame as slam::SourceFrame has it (index, t_s, image_bgr, name), and for the synthetic dive
// the simulator's own frame (its true pose and RGB image; null for real frames).
struct Frame : slam::SourceFrame {
  std::shared_ptr<const sim::DiveFrame> truth;
  float render_ms = 0;  // the simulator's time to render it (0 for real frames)
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame, or an Error: "end" after the last one; "unreadable_frame" (named) for one
  // that does not decode, after which Next() goes on; "no_signal" when a live stream sent
  // nothing for a second (Next() waits again).
  virtual Expected<Frame> Next() = 0;
  virtual std::string Describe() const = 0;
  virtual size_t size_hint() const { return 0; }  // frames, when known
  virtual bool live() const { return false; }     // frames come at their own pace
  // A live stream's counters ("input_frames", "input_dropped").
  virtual void AppendStats(std::vector<std::pair<std::string, double>>* stats) const {
    (void)stats;
  }
};

// A folder, a list or a video (slam::ImageSource).
std::unique_ptr<FrameSource> FileFrames(slam::ImageSource source);
// The camera frames of a recorded dive (egoexo-server --record DIR: frames.csv and its JPEGs),
// to run them through the pipeline again (our SLAM, another calibration). A frame file must lie
// inside DIR (a relative path without ".."); one that does not, or does not decode, is an
// "unreadable_frame". Throws InputError when DIR has no readable frames.csv.
std::unique_ptr<FrameSource> RecordingFrames(const std::string& dir);
// What `spec` names: a recording folder (it holds frames.csv and meta.json) -> RecordingFrames;
// anything else -> FileFrames(open_files()), the caller's way to open a folder, list or video.
std::unique_ptr<FrameSource> RecordingOrFiles(const std::string& spec,
                                              const std::function<slam::ImageSource()>& open_files);

// A GStreamer pipeline ending in an appsink, or a V4L2 camera (LiveCapture).
std::unique_ptr<FrameSource> LivePipelineFrames(const std::string& pipeline);
std::unique_ptr<FrameSource> LiveCameraFrames(int index);
// Frames 0 .. count-1 of the synthetic dive, rendered by `sim` (borrowed: it must outlive the
// source and be used by the consumer's thread only).
std::unique_ptr<FrameSource> SimulatedFrames(sim::DiveSimulator* sim, int count);
// The synthetic dive as a live camera: the frame whose exposure time is now (the clock starts
// at the first Next()), skipping frames when rendering falls behind, as a live camera does not
// wait either; Next() waits for the next frame's time. Never ends.
std::unique_ptr<FrameSource> LiveSimulatedFrames(sim::DiveSimulator* sim);

}  // namespace egoexo::pipeline
