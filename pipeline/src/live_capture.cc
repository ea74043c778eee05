#include "egoexo/pipeline/live_capture.h"

#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "egoexo/common/bounded_queue.h"

namespace egoexo::pipeline {

struct LiveCapture::Shared {
  std::string pipeline;  // or
  int camera_index = -1;
  std::string description;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  // The newest frame; one SLAM had no time for is replaced (and counted: dropped()).
  BoundedQueue<slam::SourceFrame> frames{1};
  std::atomic<uint64_t> received{0};
  std::atomic<bool> stop{false};
  std::atomic<bool> exited{false};  // set by the capture thread as it ends
};

namespace {

void CaptureLoop(const std::shared_ptr<LiveCapture::Shared>& s);

}  // namespace

std::string BlueRov2Pipeline(int port) {
  return "udpsrc port=" + std::to_string(port) +
         " caps=\"application/x-rtp,media=video,clock-rate=90000,encoding-name=H264\" ! "
         "rtph264depay ! avdec_h264 ! videoconvert ! video/x-raw,format=BGR ! "
         "appsink drop=true max-buffers=1 sync=false";
}

std::unique_ptr<LiveCapture> LiveCapture::OpenPipeline(const std::string& pipeline) {
  return std::unique_ptr<LiveCapture>(new LiveCapture(pipeline, -1, "stream " + pipeline));
}

std::unique_ptr<LiveCapture> LiveCapture::OpenCamera(int index) {
  return std::unique_ptr<LiveCapture>(
      new LiveCapture("", index, "camera /dev/video" + std::to_string(index)));
}

LiveCapture::LiveCapture(std::string pipeline, int camera_index, std::string description)
    : shared_(std::make_shared<Shared>()) {
  shared_->pipeline = std::move(pipeline);
  shared_->camera_index = camera_index;
  shared_->description = std::move(description);
  std::thread([s = shared_] { CaptureLoop(s); }).detach();
}

LiveCapture::~LiveCapture() {
  shared_->stop = true;
  // A thread in a read of a live stream returns within a frame; one waiting on a silent stream
  // may not return at all, and is left to the process's exit (it holds only `shared_`).
  for (int i = 0; i < 100 && !shared_->exited; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

const std::string& LiveCapture::description() const { return shared_->description; }
uint64_t LiveCapture::received() const { return shared_->received; }
uint64_t LiveCapture::dropped() const { return shared_->frames.dropped(); }

std::optional<slam::SourceFrame> LiveCapture::Next(std::chrono::milliseconds timeout) {
  return shared_->frames.Pop(timeout);
}

namespace {

void CaptureStep(LiveCapture::Shared* s, cv::VideoCapture& capture, bool* said_failure,
                 cv::Mat& image);

void CaptureLoop(const std::shared_ptr<LiveCapture::Shared>& s) {
  cv::VideoCapture capture;
  bool said_failure = false;
  cv::Mat image;
  while (!s->stop) {
    try {
      CaptureStep(s.get(), capture, &said_failure, image);
    } catch (const std::exception& e) {
      // An OpenCV or GStreamer failure must not take the server down: reopen and go on.
      std::fprintf(stderr, "egoexo-server: %s: %s; reopening\n", s->description.c_str(), e.what());
      capture.release();
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  }
  s->exited = true;
}

// One step: open the source if it is not, else read one frame and hand it over.
void CaptureStep(LiveCapture::Shared* s, cv::VideoCapture& capture, bool* said_failure,
                 cv::Mat& image) {
  if (!capture.isOpened()) {
    const bool ok = s->camera_index >= 0 ? capture.open(s->camera_index, cv::CAP_V4L2)
                                         : capture.open(s->pipeline, cv::CAP_GSTREAMER);
    if (!ok) {
      if (!*said_failure) {
        std::fprintf(stderr,
                     "egoexo-server: cannot open the %s (for a pipeline: does it end in an "
                     "appsink, are its plugins installed? gst-inspect-1.0); retrying\n",
                     s->description.c_str());
      }
      *said_failure = true;
      std::this_thread::sleep_for(std::chrono::seconds(1));
      return;
    }
    *said_failure = false;
  }
  if (!capture.read(image) || image.empty()) {
    // The stream ended (an end of stream for GStreamer): reopen it, it may come back.
    capture.release();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    return;
  }
  slam::SourceFrame frame;
  frame.index = static_cast<int>(s->received++);
  frame.t_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - s->start).count();
  if (image.channels() == 1) {
    cv::cvtColor(image, frame.image_bgr, cv::COLOR_GRAY2BGR);
  } else {
    frame.image_bgr = std::move(image);  // the next read() allocates afresh: no copy
  }
  frame.name = s->description + "#" + std::to_string(frame.index);
  s->frames.Push(std::move(frame));  // SLAM had no time for the one waiting: the newest wins
}

}  // namespace

}  // namespace egoexo::pipeline
