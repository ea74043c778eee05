#include "egoexo/pipeline/frame_source.h"

#include <algorithm>
#include <optional>
#include <thread>

#include "egoexo/common/time.h"
#include "egoexo/pipeline/live_capture.h"
#include "egoexo/sim/output.h"

namespace egoexo::pipeline {
namespace {

Frame FromSource(slam::SourceFrame f) {
  Frame out;
  static_cast<slam::SourceFrame&>(out) = std::move(f);
  return out;
}

class Files : public FrameSource {
 public:
  explicit Files(slam::ImageSource source) : source_(std::move(source)) {}
  Expected<Frame> Next() override {
    auto next = source_.Next();
    if (!next) return next.error();
    return FromSource(std::move(next.value()));
  }
  std::string Describe() const override { return source_.Describe(); }
  size_t size_hint() const override { return source_.size_hint(); }

 private:
  slam::ImageSource source_;
};

class Live : public FrameSource {
 public:
  explicit Live(std::unique_ptr<LiveCapture> capture) : capture_(std::move(capture)) {}
  Expected<Frame> Next() override {
    std::optional<slam::SourceFrame> f = capture_->Next(std::chrono::milliseconds(1000));
    if (!f) return Error{"no_signal", "no frames from the " + capture_->description()};
    return FromSource(std::move(*f));
  }
  std::string Describe() const override { return capture_->description(); }
  bool live() const override { return true; }
  void AppendStats(std::vector<std::pair<std::string, double>>* stats) const override {
    stats->emplace_back("input_frames", static_cast<double>(capture_->received()));
    stats->emplace_back("input_dropped", static_cast<double>(capture_->dropped()));
  }

 private:
  std::unique_ptr<LiveCapture> capture_;
};

class Simulated : public FrameSource {
 public:
  // count < 0: live (the frame of the wall clock's time, for ever).
  Simulated(sim::DiveSimulator* sim, int count) : sim_(sim), count_(count) {}
  Expected<Frame> Next() override {
    if (count_ >= 0 && next_ >= count_) return Error{"end", "end of the synthetic dive"};
    if (count_ < 0) PaceLive();
    const double t0 = SteadySeconds();
    auto truth = std::make_shared<sim::DiveFrame>(sim_->Render(next_++));
    Frame out;
    out.render_ms = static_cast<float>((SteadySeconds() - t0) * 1e3);
    out.index = truth->index;
    out.t_s = truth->t_s;
    out.image_bgr = sim::ToBgr(truth->image);
    out.name = "synthetic frame " + std::to_string(truth->index);
    out.truth = std::move(truth);
    return out;
  }
  std::string Describe() const override {
    return "the synthetic " + sim_->options().path + " dive (" +
           (count_ < 0 ? std::string("live") : std::to_string(count_) + " frames") + ")";
  }
  size_t size_hint() const override { return count_ < 0 ? 0 : static_cast<size_t>(count_); }
  bool live() const override { return count_ < 0; }

 private:
  using Clock = std::chrono::steady_clock;
  // Waits for the next frame's exposure time, then skips to the frame of now.
  void PaceLive() {
    const double fps = sim_->options().camera.fps;
    if (!start_) start_ = Clock::now();
    std::this_thread::sleep_until(*start_ + std::chrono::duration_cast<Clock::duration>(
                                                std::chrono::duration<double>(next_ / fps)));
    const double now_s = std::chrono::duration<double>(Clock::now() - *start_).count();
    next_ = std::max(next_, static_cast<int>(now_s * fps));
  }
  std::optional<Clock::time_point> start_;
  sim::DiveSimulator* sim_;
  int count_;
  int next_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> FileFrames(slam::ImageSource source) {
  return std::make_unique<Files>(std::move(source));
}
std::unique_ptr<FrameSource> LivePipelineFrames(const std::string& pipeline) {
  return std::make_unique<Live>(LiveCapture::OpenPipeline(pipeline));
}
std::unique_ptr<FrameSource> LiveCameraFrames(int index) {
  return std::make_unique<Live>(LiveCapture::OpenCamera(index));
}
std::unique_ptr<FrameSource> SimulatedFrames(sim::DiveSimulator* sim, int count) {
  return std::make_unique<Simulated>(sim, std::max(0, count));
}
std::unique_ptr<FrameSource> LiveSimulatedFrames(sim::DiveSimulator* sim) {
  return std::make_unique<Simulated>(sim, -1);
}

}  // namespace egoexo::pipeline
