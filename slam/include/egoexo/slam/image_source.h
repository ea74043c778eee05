// A sequential source of camera frames for the tools and the server: an image list (TUM rgb.txt
// style), a folder of images, or a video file. Start-up problems (a missing folder, an empty
// list, a video that will not open) throw InputError naming the path; a frame that fails to
// decode is an Error value so that the caller can skip it and go on. Not thread-safe: one
// thread reads a source.
#pragma once

#include <cstddef>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "egoexo/common/error.h"

namespace egoexo::slam {

struct SourceFrame {
  int index = 0;      // position in the sequence, from 0 (counts frames that failed to decode)
  double t_s = 0;     // capture time, seconds (the list's timestamp, or from the frame rate)
  cv::Mat image_bgr;  // 8-bit, 3 channels (grey images are expanded)
  std::string name;   // the image's file name, or "video.avi#12"
};

class ImageSource {
 public:
  // A list file, one frame a line: "timestamp path" (seconds; the path relative to the list's
  // folder unless absolute); '#' lines and blank lines are skipped; timestamps must increase.
  // Every listed file must exist.
  static ImageSource OpenList(const std::string& list_path);
  // The .png/.jpg/.jpeg/.bmp/.tif/.tiff files of `dir` (any case), sorted by file name
  // (byte-wise, so zero-padded numbers sort right); t_s = index / fps for fps > 0; fps = 0: the
  // names are the timestamps (seconds, or nanoseconds as EuRoC's), else InputError.
  static ImageSource OpenFolder(const std::string& dir, double fps);
  // A video file (anything cv::VideoCapture opens). t_s is the stream's timestamp when it is
  // sane (finite, increasing), else index / fps; `fps_override` > 0 replaces the file's rate and
  // then t_s = index / fps_override always.
  static ImageSource OpenVideo(const std::string& file, double fps_override = 0);
  // By what `spec` is: a directory -> OpenFolder(spec, fps); a .txt file -> OpenList; anything
  // else -> OpenVideo(spec, fps) (fps 0: the video's own rate).
  static ImageSource Open(const std::string& spec, double fps);

  ImageSource(ImageSource&&) noexcept;
  ImageSource& operator=(ImageSource&&) noexcept;
  ~ImageSource();

  // The next frame; Error code "end" after the last one, "unreadable_frame" (naming the file)
  // for an image that does not decode, after which Next() goes on with the following frame.
  Expected<SourceFrame> Next();
  // Number of frames when known (lists, folders, most videos), else 0.
  size_t size_hint() const;
  // "list rgb.txt (91 frames)", "folder images/ (120 frames, 15 fps)", "video dive.mp4 ...".
  std::string Describe() const;

 private:
  struct Impl;
  explicit ImageSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Throws InputError "frame NAME is WxH but calibration FILE says WxH" unless the frame has the
// calibrated size (a calibration for another camera or resolution gives silently wrong poses).
void CheckImageSize(const SourceFrame& frame, int width, int height, const std::string& calib_path);

}  // namespace egoexo::slam
