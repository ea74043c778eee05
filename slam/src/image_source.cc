#include "egoexo/slam/image_source.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>
#include <sstream>
#include <vector>

namespace egoexo::slam {

namespace fs = std::filesystem;

namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool IsImageFile(const fs::path& p) {
  const std::string ext = Lower(p.extension().string());
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" ||
         ext == ".tiff";
}

std::string FormatFps(double fps) {
  std::ostringstream s;
  s << fps;
  return s.str();
}

}  // namespace

// One implementation for the three kinds: image files (a list or a folder) with their times, or
// a video capture.
struct ImageSource::Impl {
  enum class Kind { kList, kFolder, kVideo } kind = Kind::kList;
  std::string path;  // the list, folder or video as given

  // Lists and folders.
  std::vector<std::string> files;
  std::vector<double> times_s;

  // Videos.
  cv::VideoCapture capture;
  double fps = 0;           // frame rate for t_s = index / fps
  bool fps_forced = false;  // the caller's rate: never use the stream's timestamps
  bool use_stream_time = true;
  double last_t_s = -1;
  size_t frame_count = 0;  // from the container, 0 when unknown
  cv::Mat pending;         // the first frame, read at open to prove the video decodes
  double pending_msec = 0;

  int next_index = 0;
};

ImageSource::ImageSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ImageSource::ImageSource(ImageSource&&) noexcept = default;
ImageSource& ImageSource::operator=(ImageSource&&) noexcept = default;
ImageSource::~ImageSource() = default;

ImageSource ImageSource::OpenList(const std::string& list_path) {
  std::ifstream in(list_path);
  if (!in) throw InputError("cannot open image list '" + list_path + "'");
  auto impl = std::make_unique<Impl>();
  impl->kind = Impl::Kind::kList;
  impl->path = list_path;
  const fs::path folder = fs::path(list_path).parent_path();
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::string where = list_path + ":" + std::to_string(line_number);
    std::istringstream fields(line);
    double t_s = 0;
    std::string rest;
    if (!(fields >> t_s) || !std::isfinite(t_s)) {
      throw InputError(where + ": expected 'timestamp path'");
    }
    std::getline(fields, rest);
    // The path is the rest of the line, so that names with spaces work.
    const size_t begin = rest.find_first_not_of(" \t");
    const size_t end = rest.find_last_not_of(" \t");
    if (begin == std::string::npos) throw InputError(where + ": expected 'timestamp path'");
    const fs::path entry = rest.substr(begin, end - begin + 1);
    const fs::path file = entry.is_absolute() ? entry : folder / entry;
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) {
      throw InputError(where + ": image '" + file.string() + "' does not exist");
    }
    if (!impl->times_s.empty() && t_s <= impl->times_s.back()) {
      throw InputError(where + ": timestamps must increase");
    }
    impl->files.push_back(file.string());
    impl->times_s.push_back(t_s);
  }
  if (impl->files.empty()) throw InputError("image list '" + list_path + "' lists no images");
  return ImageSource(std::move(impl));
}

ImageSource ImageSource::OpenFolder(const std::string& dir, double fps) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError("image folder '" + dir + "' does not exist");
  if (fps < 0 || !std::isfinite(fps)) {
    throw InputError("image folder '" + dir + "' needs a frame rate > 0 (got " + FormatFps(fps) +
                     ")");
  }
  auto impl = std::make_unique<Impl>();
  impl->kind = Impl::Kind::kFolder;
  impl->path = dir;
  impl->fps = fps;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_regular_file(ec) && IsImageFile(entry.path())) {
      impl->files.push_back(entry.path().string());
    }
  }
  if (ec) throw InputError("cannot list image folder '" + dir + "': " + ec.message());
  if (impl->files.empty()) {
    throw InputError("image folder '" + dir + "' has no .png/.jpg/.jpeg/.bmp/.tif images");
  }
  std::sort(impl->files.begin(), impl->files.end());
  if (fps > 0) {
    for (size_t i = 0; i < impl->files.size(); ++i) impl->times_s.push_back(i / fps);
    return ImageSource(std::move(impl));
  }
  // No frame rate: the names must be the timestamps (EuRoC's nanoseconds, or seconds), all of
  // them numbers, increasing in name order.
  for (const std::string& file : impl->files) {
    const std::string stem = fs::path(file).stem().string();
    char* end = nullptr;
    const double v = std::strtod(stem.c_str(), &end);
    if (stem.empty() || *end != '\0' || !std::isfinite(v) ||
        (!impl->times_s.empty() && !(v > impl->times_s.back()))) {
      throw InputError("image folder '" + dir +
                       "' needs a frame rate > 0, or image names that "
                       "are increasing timestamps ('" +
                       fs::path(file).filename().string() + "' is not)");
    }
    impl->times_s.push_back(v);
  }
  // Nanoseconds since the epoch are > 1e12 (after 1970 + 16 min); seconds are not.
  if (impl->times_s.front() > 1e12)
    for (double& t : impl->times_s) t *= 1e-9;
  return ImageSource(std::move(impl));
}

ImageSource ImageSource::OpenVideo(const std::string& file, double fps_override) {
  std::error_code ec;
  const bool is_url = file.find("://") != std::string::npos;
  if (!is_url && !fs::is_regular_file(file, ec)) {
    throw InputError("video '" + file + "' does not exist");
  }
  if (fps_override < 0 || !std::isfinite(fps_override)) {
    throw InputError("video '" + file + "': the frame rate must be > 0, not " +
                     FormatFps(fps_override));
  }
  auto impl = std::make_unique<Impl>();
  impl->kind = Impl::Kind::kVideo;
  impl->path = file;
  // FFmpeg when OpenCV has it: letting CAP_ANY try every backend on a file FFmpeg rejects
  // only adds GStreamer and image-sequence noise on stderr.
  const int backend =
      cv::videoio_registry::hasBackend(cv::CAP_FFMPEG) && !is_url ? cv::CAP_FFMPEG : cv::CAP_ANY;
  try {
    impl->capture.open(file, backend);
  } catch (const cv::Exception& e) {
    throw InputError("cannot open video '" + file + "': " + e.err);
  }
  if (!impl->capture.isOpened()) throw InputError("cannot open video '" + file + "'");
  const double file_fps = impl->capture.get(cv::CAP_PROP_FPS);
  const bool file_fps_sane = std::isfinite(file_fps) && file_fps > 0 && file_fps < 10000;
  if (fps_override > 0) {
    impl->fps = fps_override;
    impl->fps_forced = true;
  } else if (file_fps_sane) {
    impl->fps = file_fps;
  } else {
    throw InputError("video '" + file + "' does not say its frame rate; give one");
  }
  const double count = impl->capture.get(cv::CAP_PROP_FRAME_COUNT);
  if (std::isfinite(count) && count > 0 && count < 1e9) {
    impl->frame_count = static_cast<size_t>(count);
  }
  // Read the first frame now: a file that opens but does not decode is a start-up error.
  bool first_ok = false;
  try {
    first_ok = impl->capture.read(impl->pending) && !impl->pending.empty();
  } catch (const cv::Exception&) {
    first_ok = false;
  }
  if (!first_ok) throw InputError("video '" + file + "' has no frame that decodes");
  impl->pending_msec = impl->capture.get(cv::CAP_PROP_POS_MSEC);
  return ImageSource(std::move(impl));
}

ImageSource ImageSource::Open(const std::string& spec, double fps) {
  std::error_code ec;
  if (fs::is_directory(spec, ec)) return OpenFolder(spec, fps);
  if (Lower(fs::path(spec).extension().string()) == ".txt") return OpenList(spec);
  return OpenVideo(spec, fps);
}

Expected<SourceFrame> ImageSource::Next() {
  Impl& s = *impl_;
  SourceFrame frame;
  frame.index = s.next_index;
  if (s.kind != Impl::Kind::kVideo) {
    if (static_cast<size_t>(s.next_index) >= s.files.size()) {
      return Error{"end", "end of " + Describe()};
    }
    const std::string& file = s.files[s.next_index];
    frame.t_s = s.times_s[s.next_index];
    frame.name = fs::path(file).filename().string();
    ++s.next_index;
    cv::Mat image;
    try {
      image = cv::imread(file, cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
      image.release();
    }
    if (image.empty()) {
      return Error{"unreadable_frame", "cannot decode image '" + file + "' (frame " +
                                           std::to_string(frame.index) + ")"};
    }
    frame.image_bgr = std::move(image);
    return frame;
  }

  cv::Mat image;
  double msec = 0;
  if (!s.pending.empty()) {
    image = std::move(s.pending);
    s.pending = cv::Mat();
    msec = s.pending_msec;
  } else {
    bool ok = false;
    try {
      ok = s.capture.read(image) && !image.empty();
    } catch (const cv::Exception&) {
      ok = false;  // a damaged stream: treat as its end rather than crash
    }
    // VideoCapture cannot tell a damaged frame from the end of the stream, so both end here.
    if (!ok) return Error{"end", "end of " + Describe()};
    msec = s.capture.get(cv::CAP_PROP_POS_MSEC);
  }
  frame.name = fs::path(s.path).filename().string() + "#" + std::to_string(frame.index);
  ++s.next_index;
  double t_s = msec / 1000.0;
  // The stream's timestamp is used while it is sane; once it is not (a container without
  // timestamps reports 0 for every frame), the frame rate is used from there on.
  if (s.fps_forced || !s.use_stream_time || !std::isfinite(t_s) || t_s < 0 ||
      (frame.index > 0 && t_s <= s.last_t_s)) {
    s.use_stream_time = false;
    t_s = frame.index / s.fps;
    if (t_s <= s.last_t_s) t_s = s.last_t_s + 1.0 / s.fps;  // keep times increasing
  }
  s.last_t_s = t_s;
  frame.t_s = t_s;
  if (image.channels() == 1) {
    cv::cvtColor(image, frame.image_bgr, cv::COLOR_GRAY2BGR);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, frame.image_bgr, cv::COLOR_BGRA2BGR);
  } else {
    frame.image_bgr = std::move(image);
  }
  return frame;
}

size_t ImageSource::size_hint() const {
  return impl_->kind == Impl::Kind::kVideo ? impl_->frame_count : impl_->files.size();
}

std::string ImageSource::Describe() const {
  const Impl& s = *impl_;
  switch (s.kind) {
    case Impl::Kind::kList:
      return "image list '" + s.path + "' (" + std::to_string(s.files.size()) + " frames)";
    case Impl::Kind::kFolder:
      return "image folder '" + s.path + "' (" + std::to_string(s.files.size()) + " frames, " +
             (s.fps > 0 ? FormatFps(s.fps) + " fps)" : "timestamps from the names)");
    case Impl::Kind::kVideo:
      return "video '" + s.path + "' (" +
             (s.frame_count ? std::to_string(s.frame_count) + " frames, " : "") + FormatFps(s.fps) +
             " fps" + (s.fps_forced ? " given" : "") + ")";
  }
  return s.path;
}

void CheckImageSize(const SourceFrame& frame, int width, int height,
                    const std::string& calib_path) {
  if (frame.image_bgr.cols == width && frame.image_bgr.rows == height) return;
  throw InputError("frame " + frame.name + " is " + std::to_string(frame.image_bgr.cols) + "x" +
                   std::to_string(frame.image_bgr.rows) + " but calibration " + calib_path +
                   " says " + std::to_string(width) + "x" + std::to_string(height));
}

}  // namespace egoexo::slam
