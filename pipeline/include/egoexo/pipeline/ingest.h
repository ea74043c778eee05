// The first stages of the data flow as one step (docs/ARCHITECTURE.md "Data flow"): the next
// frame from a FrameSource, checked against the calibration, paced to its timestamps when asked,
// and posed by a PoseSource. The server's file and live input and egoexo-ground loop over it.
//
// Threading: one thread calls Next() (the ingest thread); it owns neither source.
#pragma once

#include <chrono>
#include <optional>
#include <string>

#include "egoexo/common/error.h"
#include "egoexo/pipeline/frame_source.h"
#include "egoexo/pipeline/pose_source.h"

namespace egoexo::pipeline {

struct IngestOptions {
  // Frames at their timestamps (a file played as if live); else as fast as they are posed.
  bool realtime = false;
};

struct IngestStep {
  Frame frame;
  PoseResult pose;
};

class Ingest {
 public:
  // `width` x `height`: the calibration's image size (`calib_path` names it in messages).
  Ingest(FrameSource* frames, PoseSource* poses, int width, int height, std::string calib_path,
         IngestOptions options = {});

  // The next posed frame, or an Error: the frame source's ("end", "unreadable_frame",
  // "no_signal"); "wrong_size" for a frame the calibration does not fit (its poses would be
  // silently wrong: stop); "frame_failed" when posing it threw (named; the frame is skipped).
  Expected<IngestStep> Next();

 private:
  FrameSource* frames_;
  PoseSource* poses_;
  int width_, height_;
  std::string calib_path_;
  IngestOptions options_;
  std::optional<std::chrono::steady_clock::time_point> start_;  // the first frame's arrival
  double first_t_s_ = 0;
};

}  // namespace egoexo::pipeline
