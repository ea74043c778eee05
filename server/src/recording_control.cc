#include "recording_control.h"

#include <ctime>
#include <filesystem>

#include "egoexo/common/time.h"

namespace egoexo::server {
namespace {

// "20261222-110512" for ".../recordings/20261222-110512/" (what clients see; not the path).
std::string FolderName(const std::string& dir) {
  std::filesystem::path p(dir);
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

}  // namespace

RecordingControl::RecordingControl(std::string recordings_dir, std::string source,
                                   CameraModel camera)
    : recordings_dir_(std::move(recordings_dir)),
      source_(std::move(source)),
      camera_(std::move(camera)) {}

RecordingControl::~RecordingControl() {
  std::unique_ptr<Recorder> last;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last = std::move(recorder_);
  }
  if (last) {
    last.reset();  // writes what is queued
    std::fprintf(stderr, "egoexo-server: recording in %s closed\n", dir_.c_str());
  }
  for (std::thread& t : closers_) t.join();
}

void RecordingControl::Submit(const std::shared_ptr<const SceneState>& state) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (recorder_) recorder_->Submit(state);
}

std::string RecordingControl::NewFolder() const {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char name[32];
  std::strftime(name, sizeof(name), "%Y%m%d-%H%M%S", &utc);
  std::string folder = name;
  std::error_code ec;
  for (int n = 2; std::filesystem::exists(std::filesystem::path(recordings_dir_) / folder, ec); ++n)
    folder = std::string(name) + "-" + std::to_string(n);
  return (std::filesystem::path(recordings_dir_) / folder).string();
}

std::optional<Error> RecordingControl::Start(const std::string& dir, const std::string& by,
                                             const std::string& mcap) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (recorder_)
    return Error{"busy", "already recording into " + FolderName(dir_) + " (started by " + by_ +
                             "): stop it first"};
  if (dir.empty() && recordings_dir_.empty())
    return Error{"unsupported", "this server does not record from the page (--recordings DIR)"};
  const std::string target = dir.empty() ? NewFolder() : dir;
  try {
    // Creating the folder and meta.json: a few small writes, no more.
    auto recorder = std::make_unique<Recorder>(target, source_, camera_, mcap);
    recorder->Start();
    recorder_ = std::move(recorder);
  } catch (const InputError& e) {
    return Error{"io_error", std::string("cannot record: ") + e.what()};
  }
  dir_ = target;
  by_ = by;
  started_s_ = SteadySeconds();
  std::fprintf(stderr, "egoexo-server: recording into %s (started by %s)\n", dir_.c_str(),
               by_.c_str());
  return std::nullopt;
}

Expected<std::string> RecordingControl::Stop() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!recorder_) return Error{"not_recording", "nothing is being recorded"};
  // The recorder writes what it has queued as it is destroyed: on a thread of its own.
  closers_.emplace_back([r = std::move(recorder_), dir = dir_]() mutable {
    r.reset();
    std::fprintf(stderr, "egoexo-server: recording in %s closed\n", dir.c_str());
  });
  return dir_;
}

std::optional<proto::SceneSummary::Recording> RecordingControl::Status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!recorder_) return std::nullopt;
  proto::SceneSummary::Recording status = recorder_->Status();
  status.elapsed_s = SteadySeconds() - started_s_;
  status.folder = FolderName(dir_);
  status.by = by_;
  return status;
}

}  // namespace egoexo::server
