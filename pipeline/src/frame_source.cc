#include "egoexo/pipeline/frame_source.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "egoexo/common/files.h"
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

class Recorded : public FrameSource {
 public:
  explicit Recorded(const std::string& dir) : dir_(dir) {
    std::ifstream csv(dir_ / "frames.csv");
    if (!csv) throw InputError("'" + dir + "' has no readable frames.csv");
    std::string line;
    std::getline(csv, line);  // header: number,t_s,pose_valid,tracking_state,file,...
    for (int number = 2; std::getline(csv, line); ++number) {
      std::stringstream fields(line);
      std::string frame, t, pose_valid, state, file;
      std::getline(fields, frame, ',');
      std::getline(fields, t, ',');
      std::getline(fields, pose_valid, ',');
      std::getline(fields, state, ',');
      std::getline(fields, file, ',');
      char* end = nullptr;
      const double t_s = std::strtod(t.c_str(), &end);
      // A damaged line (a recording cut off mid-line, or edited) is named when its turn comes.
      if (t.empty() || *end || !std::isfinite(t_s) || file.empty()) {
        entries_.push_back({NAN, "frames.csv line " + std::to_string(number)});
      } else {
        entries_.push_back({t_s, file});
      }
    }
    if (entries_.empty()) throw InputError("'" + dir + "' holds no frames");
  }
  Expected<Frame> Next() override {
    if (next_ >= entries_.size()) return Error{"end", "end of the recording"};
    const int index = static_cast<int>(next_);
    const Entry& e = entries_[next_++];
    const std::string where = (dir_ / "frames.csv").string();
    if (!std::isfinite(e.t_s))
      return Error{"unreadable_frame", where + ": " + e.file + " is malformed"};
    // Only regular files inside the recording: no absolute paths, no way up, no symlink out.
    const auto path = FileInside(dir_, e.file);
    if (!path.ok()) return Error{"unreadable_frame", where + ": frame " + path.error().message};
    Frame out;
    out.index = index;
    out.t_s = e.t_s;
    out.name = path->string();
    out.image_bgr = cv::imread(out.name, cv::IMREAD_COLOR);
    if (out.image_bgr.empty()) return Error{"unreadable_frame", "cannot decode " + out.name};
    return out;
  }
  std::string Describe() const override {
    return "recording " + dir_.string() + " (" + std::to_string(entries_.size()) + " frames)";
  }
  size_t size_hint() const override { return entries_.size(); }

 private:
  struct Entry {
    double t_s;        // NaN: the line is malformed (`file` then names the line)
    std::string file;  // relative to the recording
  };
  std::filesystem::path dir_;
  std::vector<Entry> entries_;
  size_t next_ = 0;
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
std::unique_ptr<FrameSource> RecordingFrames(const std::string& dir) {
  return std::make_unique<Recorded>(dir);
}
std::unique_ptr<FrameSource> RecordingOrFiles(
    const std::string& spec, const std::function<slam::ImageSource()>& open_files) {
  std::error_code ec;
  const bool recording = std::filesystem::is_directory(spec, ec) &&
                         std::filesystem::exists(std::filesystem::path(spec) / "frames.csv", ec) &&
                         std::filesystem::exists(std::filesystem::path(spec) / "meta.json", ec);
  return recording ? RecordingFrames(spec) : FileFrames(open_files());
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
