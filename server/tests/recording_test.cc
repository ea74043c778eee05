// A recording is untrusted input (issue 22): ReadRecording must refuse, with a message naming the
// file and the problem, what used to reach a CHECK, leak a file from outside the recording, or
// exhaust memory. Each recording here is made by the Recorder (meta.json and the headers), then
// given one defect.
#include "recording.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "egoexo/common/error.h"
#include "egoexo/renderer/jpeg.h"

namespace egoexo::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kWidth = 64, kHeight = 48;
const char* kPose = "0,0,1,0,0,0,1";  // tx,ty,tz,qx,qy,qz,qw

CameraModel TestCamera() {
  CameraModel c;
  c.K = PinholeIntrinsics::FromHorizontalFov(80, kWidth, kHeight);
  return c;
}

void WriteJpeg(const fs::path& path, int width, int height) {
  JpegCodec codec;
  ImageRgb8 image(width, height);
  std::vector<uint8_t> jpeg;
  codec.Encode(image, 80, &jpeg);
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(jpeg.data()), static_cast<std::streamsize>(jpeg.size()));
}

// A frames.csv line for frame `number` stored in `file`, with the given poses.
std::string Line(int number, const std::string& file, const std::string& cam = kPose,
                 const std::string& body = kPose) {
  return std::to_string(number) + "," + std::to_string(number * 0.1) + ",1,tracking," + file + "," +
         cam + "," + body + ",,,0\n";
}

class RecordingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("egoexo_recording_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    { Recorder recorder(dir_.string(), "test", TestCamera()); }
    for (int n = 1; n <= 3; ++n) WriteJpeg(Frame(n), kWidth, kHeight);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path Frame(int n) const {
    char name[32];
    std::snprintf(name, sizeof(name), "frames/%08d.jpg", n);
    return dir_ / name;
  }
  static std::string FrameName(int n) {
    char name[32];
    std::snprintf(name, sizeof(name), "frames/%08d.jpg", n);
    return name;
  }
  // frames.csv: three good frames, with `middle` (a whole line) as the second.
  void WriteFrames(const std::string& middle) const {
    std::ofstream(dir_ / "frames.csv", std::ios::app)
        << Line(1, FrameName(1)) << middle << Line(3, FrameName(3));
  }
  void EditCamera(const char* key, const json& value) const {
    json meta = json::parse(std::ifstream(dir_ / "meta.json"));
    meta["camera"][key] = value;
    std::ofstream(dir_ / "meta.json") << meta.dump();
  }
  // ReadRecording's InputError text ("" if it read the recording).
  std::string Error() const {
    try {
      ReadRecording(dir_.string());
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

TEST_F(RecordingTest, AGoodRecordingReads) {
  WriteFrames(Line(2, FrameName(2)));
  const Recording r = ReadRecording(dir_.string());
  EXPECT_EQ(r.frames.size(), 3u);
  EXPECT_EQ(r.camera.K.width, kWidth);
}

TEST_F(RecordingTest, CameraSizesAndFocalLengthsAreChecked) {
  WriteFrames(Line(2, FrameName(2)));
  const std::vector<std::pair<const char*, json>> bad = {
      {"width", 0},     {"width", -64}, {"width", 1e10},   {"width", 100000},
      {"height", 64.5}, {"fx", 0},      {"fy", -300},      {"fx", 1e300},
      {"cx", "middle"}, {"k1", 1e6},    {"width", nullptr}};
  for (const auto& [key, value] : bad) {
    SetUp();
    WriteFrames(Line(2, FrameName(2)));
    EditCamera(key, value);
    const std::string e = Error();
    EXPECT_NE(e.find(std::string("camera.") + key), std::string::npos)
        << key << " = " << value.dump() << ": " << e;
  }
}

TEST_F(RecordingTest, AFrameOfAnotherSizeThanTheCameraIsRefused) {
  WriteJpeg(Frame(2), 2 * kWidth, kHeight);
  WriteFrames(Line(2, FrameName(2)));
  const std::string e = Error();
  EXPECT_NE(e.find("line 3"), std::string::npos) << e;
  EXPECT_NE(e.find("128x48"), std::string::npos) << e;
  EXPECT_NE(e.find("64x48"), std::string::npos) << e;
}

TEST_F(RecordingTest, NonFiniteFarOrBrokenPosesAreRefused) {
  for (const std::string& pose : {std::string("nan,0,1,0,0,0,1"), std::string("0,1e300,1,0,0,0,1"),
                                  std::string("0,0,1,0,0,0,0"), std::string("0,0,1,1e300,0,0,1"),
                                  std::string("0,0,1,inf,0,0,1")}) {
    for (bool camera : {true, false}) {
      SetUp();
      WriteFrames(camera ? Line(2, FrameName(2), pose) : Line(2, FrameName(2), kPose, pose));
      const std::string e = Error();
      EXPECT_NE(e.find("line 3"), std::string::npos) << pose << ": " << e;
      const bool quaternion =
          pose.rfind("nan", 0) != 0 && pose.find(",1e300,1,") == std::string::npos;
      EXPECT_NE(e.find(quaternion ? "not a unit quaternion"
                       : camera   ? "camera pose"
                                  : "vehicle pose"),
                std::string::npos)
          << pose << ": " << e;
    }
  }
}

TEST_F(RecordingTest, FramePathsStayInsideTheRecording) {
  // Outside files (absolute, "..", a symlink out), a device and a folder: each refused by name.
  const fs::path outside = dir_.string() + "_outside.jpg";
  WriteJpeg(outside, kWidth, kHeight);
  fs::create_symlink(outside, dir_ / "frames" / "link.jpg");
  fs::create_symlink(Frame(1), dir_ / "frames" / "inside.jpg");  // a symlink inside is fine
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"/etc/passwd", "absolute"},
      {"../" + outside.filename().string(), "(..)"},
      {"frames/../../" + outside.filename().string(), "(..)"},
      {"frames/link.jpg", "symlink"},
      {"/dev/zero", "absolute"},
      {"frames", "not a file"},
      {"frames/none.jpg", "missing"}};
  for (const auto& [file, why] : bad) {
    std::ofstream(dir_ / "frames.csv", std::ios::trunc)
        << "header\n"
        << Line(1, FrameName(1)) << Line(2, file) << Line(3, FrameName(3));
    const std::string e = Error();
    EXPECT_NE(e.find("line 3"), std::string::npos) << file << ": " << e;
    EXPECT_NE(e.find(why), std::string::npos) << file << ": " << e;
  }
  std::ofstream(dir_ / "frames.csv", std::ios::trunc)
      << "header\n"
      << Line(1, FrameName(1)) << Line(2, "frames/inside.jpg") << Line(3, FrameName(3));
  EXPECT_EQ(Error(), "");
  // A device linked from inside: not a regular file.
  fs::create_symlink("/dev/zero", dir_ / "frames" / "zero.jpg");
  std::ofstream(dir_ / "frames.csv", std::ios::trunc)
      << "header\n"
      << Line(1, FrameName(1)) << Line(2, "frames/zero.jpg") << Line(3, FrameName(3));
  EXPECT_NE(Error().find("not a file"), std::string::npos) << Error();
  fs::remove(outside);
}

TEST_F(RecordingTest, AGroundTextureThatClaimsAHugeSizeIsRefusedBeforeDecoding) {
  WriteFrames(Line(2, FrameName(2)));
  std::ofstream(dir_ / "ground" / "0_0.ply")
      << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nproperty float u\nproperty float v\nelement face 1\n"
         "property list uchar int vertex_indices\nend_header\n"
         "0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n";
  // A PNG signature and an IHDR chunk claiming 16000x16000 (a real one compresses to ~750 KB).
  const unsigned char png[] = {0x89, 'P', 'N',  'G',  '\r', '\n', 0x1a, '\n', 0,    0,
                               0,    13,  'I',  'H',  'D',  'R',  0,    0,    0x3e, 0x80,
                               0,    0,   0x3e, 0x80, 8,    2,    0,    0,    0};
  std::ofstream(dir_ / "ground" / "0_0.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png), sizeof(png));
  std::string e = Error();
  EXPECT_NE(e.find("16000x16000"), std::string::npos) << e;
  EXPECT_NE(e.find("0_0.png"), std::string::npos) << e;
  // Not a PNG at all; then a vertex 1e30 m away ("nan" does not parse: a damaged tile, left out).
  std::ofstream(dir_ / "ground" / "0_0.png", std::ios::trunc) << "GIF89a";
  EXPECT_NE(Error().find("is not a PNG"), std::string::npos) << Error();
  fs::remove(dir_ / "ground" / "0_0.png");
  EXPECT_EQ(Error(), "");  // a tile without a texture reads
  std::ofstream(dir_ / "ground" / "1_0.ply")
      << "ply\nelement vertex 3\nelement face 1\nend_header\n"
         "0 0 1e30 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n";
  e = Error();
  EXPECT_NE(e.find("1_0.ply"), std::string::npos) << e;
  EXPECT_NE(e.find("not finite"), std::string::npos) << e;
}

}  // namespace
}  // namespace egoexo::server
