#include "egoexo/slam/image_source.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

namespace egoexo::slam {
namespace {

namespace fs = std::filesystem;

// A fresh, empty folder under the temp directory.
fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("egoexo_source_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A small image whose pixel values encode `value` (to check the order of frames).
cv::Mat TestImage(int value, int width = 32, int height = 24) {
  return cv::Mat(height, width, CV_8UC3, cv::Scalar(value, 255 - value, 7));
}

void Write(const fs::path& file, const cv::Mat& image) {
  ASSERT_TRUE(cv::imwrite(file.string(), image)) << file;
}

std::string ErrorMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(ImageSource, FolderIsSortedByNameWithTimesFromTheFrameRate) {
  const fs::path dir = TempDir("folder");
  // Written out of order, mixed formats and case, plus files that are not images.
  Write(dir / "frame_002.png", TestImage(20));
  Write(dir / "frame_000.jpg", TestImage(0));
  Write(dir / "frame_001.PNG", TestImage(10));
  Write(dir / "frame_003.bmp", TestImage(30));
  std::ofstream(dir / "notes.txt") << "not an image\n";
  fs::create_directories(dir / "sub.png");  // a folder, not a file

  ImageSource source = ImageSource::OpenFolder(dir.string(), 10.0);
  EXPECT_EQ(source.size_hint(), 4u);
  EXPECT_NE(source.Describe().find("4 frames"), std::string::npos) << source.Describe();
  const char* names[] = {"frame_000.jpg", "frame_001.PNG", "frame_002.png", "frame_003.bmp"};
  for (int i = 0; i < 4; ++i) {
    auto frame = source.Next();
    ASSERT_TRUE(frame.ok()) << frame.error().message;
    EXPECT_EQ(frame->index, i);
    EXPECT_DOUBLE_EQ(frame->t_s, i / 10.0);
    EXPECT_EQ(frame->name, names[i]);
    EXPECT_EQ(frame->image_bgr.type(), CV_8UC3);
    EXPECT_EQ(frame->image_bgr.cols, 32);
    EXPECT_NEAR(frame->image_bgr.at<cv::Vec3b>(5, 5)[0], i * 10, 3);  // jpg is lossy
  }
  auto end = source.Next();
  ASSERT_FALSE(end.ok());
  EXPECT_EQ(end.error().code, "end");
  EXPECT_EQ(source.Next().error().code, "end");  // and it stays at the end
}

TEST(ImageSource, ListReadsTimestampsAndRelativeAndAbsolutePaths) {
  const fs::path dir = TempDir("list");
  fs::create_directories(dir / "images");
  Write(dir / "images" / "a.png", TestImage(1));
  Write(dir / "images" / "b c.png", TestImage(2));  // a name with a space
  Write(dir / "elsewhere.png", TestImage(3));
  const fs::path list = dir / "rgb.txt";
  std::ofstream(list) << "# timestamp filename\n"
                      << "\n"
                      << "1.5 images/a.png\n"
                      << "   # an indented comment\n"
                      << "1.75 images/b c.png\r\n"
                      << "2.0 " << (dir / "elsewhere.png").string() << "\n";
  ImageSource source = ImageSource::Open(list.string(), 0);
  EXPECT_EQ(source.size_hint(), 3u);
  const double times[] = {1.5, 1.75, 2.0};
  const char* names[] = {"a.png", "b c.png", "elsewhere.png"};
  for (int i = 0; i < 3; ++i) {
    auto frame = source.Next();
    ASSERT_TRUE(frame.ok()) << frame.error().message;
    EXPECT_EQ(frame->index, i);
    EXPECT_DOUBLE_EQ(frame->t_s, times[i]);
    EXPECT_EQ(frame->name, names[i]);
    EXPECT_EQ(frame->image_bgr.at<cv::Vec3b>(0, 0)[0], i + 1);
  }
  EXPECT_EQ(source.Next().error().code, "end");
}

TEST(ImageSource, ListProblemsNameTheListAndTheLine) {
  const fs::path dir = TempDir("bad_list");
  Write(dir / "a.png", TestImage(1));
  const std::string empty = (dir / "empty.txt").string();
  std::ofstream(empty) << "# only a comment\n\n";
  EXPECT_NE(ErrorMessage([&] { ImageSource::OpenList(empty); }).find(empty), std::string::npos);

  const std::string malformed = (dir / "malformed.txt").string();
  std::ofstream(malformed) << "# header\n0.0 a.png\nzero a.png\n";
  EXPECT_NE(ErrorMessage([&] { ImageSource::OpenList(malformed); }).find(malformed + ":3"),
            std::string::npos);

  const std::string no_path = (dir / "no_path.txt").string();
  std::ofstream(no_path) << "0.0\n";
  EXPECT_NE(ErrorMessage([&] { ImageSource::OpenList(no_path); }).find(no_path + ":1"),
            std::string::npos);

  const std::string missing = (dir / "missing.txt").string();
  std::ofstream(missing) << "0.0 a.png\n0.1 gone.png\n";
  const std::string message = ErrorMessage([&] { ImageSource::OpenList(missing); });
  EXPECT_NE(message.find(missing + ":2"), std::string::npos) << message;
  EXPECT_NE(message.find("gone.png"), std::string::npos) << message;

  const std::string backwards = (dir / "backwards.txt").string();
  std::ofstream(backwards) << "1.0 a.png\n0.5 a.png\n";
  EXPECT_NE(ErrorMessage([&] { ImageSource::OpenList(backwards); }).find(backwards + ":2"),
            std::string::npos);

  const std::string absent = (dir / "absent.txt").string();
  EXPECT_NE(ErrorMessage([&] { ImageSource::OpenList(absent); }).find(absent), std::string::npos);
}

TEST(ImageSource, CorruptImageIsUnreadableFrameAndTheNextStillComes) {
  const fs::path dir = TempDir("corrupt");
  Write(dir / "0.png", TestImage(0));
  std::ofstream(dir / "1.png", std::ios::binary) << "\x89PNG\r\n\x1a\n garbage, not a png";
  Write(dir / "2.png", TestImage(20));
  ImageSource source = ImageSource::OpenFolder(dir.string(), 5);
  ASSERT_TRUE(source.Next().ok());
  auto bad = source.Next();
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, "unreadable_frame");
  EXPECT_NE(bad.error().message.find("1.png"), std::string::npos) << bad.error().message;
  auto next = source.Next();
  ASSERT_TRUE(next.ok()) << next.error().message;
  EXPECT_EQ(next->index, 2);
  EXPECT_DOUBLE_EQ(next->t_s, 0.4);
  EXPECT_EQ(next->name, "2.png");
  EXPECT_EQ(source.Next().error().code, "end");
}

TEST(ImageSource, FolderWithoutAFrameRateTakesItsTimestampsFromTheNames) {
  const fs::path dir = TempDir("named");
  Write(dir / "1403636579813555456.png", TestImage(1));  // EuRoC: nanoseconds
  Write(dir / "1403636579763555584.png", TestImage(0));
  ImageSource source = ImageSource::OpenFolder(dir.string(), 0);
  EXPECT_NE(source.Describe().find("timestamps from the names"), std::string::npos);
  auto a = source.Next();
  auto b = source.Next();
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NEAR(a->t_s, 1403636579.763555584, 1e-6);
  EXPECT_NEAR(b->t_s - a->t_s, 0.05, 1e-6);
  const fs::path seconds = TempDir("named_s");
  Write(seconds / "12.5.png", TestImage(0));
  Write(seconds / "13.0.png", TestImage(1));
  EXPECT_NEAR(ImageSource::OpenFolder(seconds.string(), 0).Next()->t_s, 12.5, 1e-12);
}

TEST(ImageSource, FolderProblemsThrowNamingThePath) {
  const fs::path dir = TempDir("empty");
  std::ofstream(dir / "readme.md") << "no images here\n";
  EXPECT_NE(ErrorMessage([&] { ImageSource::OpenFolder(dir.string(), 10); }).find(dir.string()),
            std::string::npos);
  const std::string gone = (dir / "gone").string();
  EXPECT_NE(ErrorMessage([&] { ImageSource::OpenFolder(gone, 10); }).find(gone), std::string::npos);
  Write(dir / "a.png", TestImage(1));
  EXPECT_NE(ErrorMessage([&] { ImageSource::OpenFolder(dir.string(), 0); }).find("frame rate"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([&] { ImageSource::Open(gone + ".mp4", 0); }).find(gone + ".mp4"),
            std::string::npos);
}

// Writes `frames` MJPG frames into an .avi (an encoder every OpenCV build with FFmpeg has).
fs::path WriteVideo(const fs::path& dir, int frames, double fps) {
  const fs::path file = dir / "clip.avi";
  cv::VideoWriter writer(file.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                         cv::Size(64, 48));
  EXPECT_TRUE(writer.isOpened()) << "this OpenCV cannot write MJPG .avi";
  for (int i = 0; i < frames; ++i) writer.write(TestImage(i * 10, 64, 48));
  writer.release();
  return file;
}

TEST(ImageSource, VideoReadsBackEveryFrameWithTimes) {
  const fs::path dir = TempDir("video");
  const fs::path file = WriteVideo(dir, 12, 25.0);
  ImageSource source = ImageSource::Open(file.string(), 0);
  EXPECT_EQ(source.size_hint(), 12u);
  EXPECT_NE(source.Describe().find("clip.avi"), std::string::npos);
  int count = 0;
  while (true) {
    auto frame = source.Next();
    if (!frame.ok()) {
      EXPECT_EQ(frame.error().code, "end");
      break;
    }
    EXPECT_EQ(frame->index, count);
    EXPECT_NEAR(frame->t_s, count / 25.0, 1e-3);
    EXPECT_EQ(frame->image_bgr.type(), CV_8UC3);
    EXPECT_EQ(frame->image_bgr.cols, 64);
    EXPECT_EQ(frame->name, "clip.avi#" + std::to_string(count));
    EXPECT_NEAR(frame->image_bgr.at<cv::Vec3b>(20, 20)[0], count * 10, 8);
    ++count;
  }
  EXPECT_EQ(count, 12);

  // The caller's rate replaces the file's.
  ImageSource slow = ImageSource::OpenVideo(file.string(), 2.0);
  ASSERT_TRUE(slow.Next().ok());
  auto second = slow.Next();
  ASSERT_TRUE(second.ok());
  EXPECT_DOUBLE_EQ(second->t_s, 0.5);
}

TEST(ImageSource, TruncatedVideoEndsEarlyOrFailsClearly) {
  const fs::path dir = TempDir("truncated");
  const fs::path file = WriteVideo(dir, 20, 10.0);
  const auto full_size = fs::file_size(file);
  fs::resize_file(file, full_size / 2);
  int count = 0;
  try {
    ImageSource source = ImageSource::OpenVideo(file.string());
    while (source.Next().ok() && count < 100) ++count;
    EXPECT_LT(count, 20);
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
  // Cut to a few bytes, it cannot be a video at all.
  fs::resize_file(file, 16);
  const std::string message = ErrorMessage([&] { ImageSource::OpenVideo(file.string()); });
  EXPECT_NE(message.find(file.string()), std::string::npos) << message;
}

TEST(ImageSource, CheckImageSizeNamesFrameAndCalibration) {
  SourceFrame frame;
  frame.name = "000001.png";
  frame.image_bgr = TestImage(0, 32, 24);
  EXPECT_NO_THROW(CheckImageSize(frame, 32, 24, "calib.yaml"));
  const std::string message = ErrorMessage([&] { CheckImageSize(frame, 640, 480, "calib.yaml"); });
  EXPECT_EQ(message, "frame 000001.png is 32x24 but calibration calib.yaml says 640x480");
}

TEST(ImageSource, OpensTheSharedKittiList) {
  const char* source_dir = std::getenv("EGOEXO_SOURCE_DIR");
  ASSERT_NE(source_dir, nullptr) << "EGOEXO_SOURCE_DIR is set by ctest";
  const fs::path list =
      fs::path(source_dir) / ".." / "shared" / "data" / "kitti-odometry-00-f0-90" / "rgb.txt";
  ASSERT_TRUE(fs::exists(list)) << "missing test data " << list;
  ImageSource source = ImageSource::Open(list.string(), 0);
  EXPECT_EQ(source.size_hint(), 91u);
  auto first = source.Next();
  ASSERT_TRUE(first.ok()) << first.error().message;
  EXPECT_EQ(first->name, "000000.png");
  EXPECT_EQ(first->t_s, 0.0);
  EXPECT_EQ(first->image_bgr.cols, 1241);
  EXPECT_EQ(first->image_bgr.rows, 376);
  EXPECT_EQ(first->image_bgr.channels(), 3);
  auto second = source.Next();
  ASSERT_TRUE(second.ok());
  EXPECT_DOUBLE_EQ(second->t_s, 0.103736);
}

}  // namespace
}  // namespace egoexo::slam
