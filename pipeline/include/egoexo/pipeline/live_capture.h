// A live video source (issue 9): a V4L2 camera or a GStreamer pipeline (a BlueROV2 streams
// H.264 over RTP on UDP port 5600), read through OpenCV on its own thread so that a slow
// pipeline never holds the camera back: only the newest frame is kept, the ones SLAM had no
// time for are dropped and counted. The source is opened on that thread too (OpenCV's
// GStreamer backend waits for the first buffer of a network stream), and reopened when it fails,
// so a stream that has not started or has stopped never blocks the server.
//
// Threading: Next() from one consumer thread. The capture thread may sit in a blocking read of a
// silent stream; it shares its state through a shared_ptr and is detached on destruction, ending
// on its own at the next frame or with the process.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include "egoexo/slam/image_source.h"

namespace egoexo::pipeline {

// The GStreamer pipeline for a BlueROV2's camera: H.264 in RTP on UDP `port` (its default 5600).
std::string BlueRov2Pipeline(int port = 5600);

class LiveCapture {
 public:
  // A pipeline ending in an appsink (OpenCV's GStreamer backend), or a V4L2 camera index.
  static std::unique_ptr<LiveCapture> OpenPipeline(const std::string& pipeline);
  static std::unique_ptr<LiveCapture> OpenCamera(int index);
  ~LiveCapture();

  // The newest frame not yet taken, waiting up to `timeout`; nothing when none came (the stream
  // stopped or has not started). t_s: seconds since the capture started, at arrival.
  std::optional<slam::SourceFrame> Next(std::chrono::milliseconds timeout);
  uint64_t received() const;
  uint64_t dropped() const;
  const std::string& description() const;

  struct Shared;  // the capture thread's state (live_capture.cc)

 private:
  LiveCapture(std::string pipeline, int camera_index, std::string description);

  std::shared_ptr<Shared> shared_;
};

}  // namespace egoexo::pipeline
