// Fuzz target for the small files a user names at start (issue 22: every file input is
// untrusted): the config file (--config, JSON), the calibration (--calib, ORB-SLAM3's YAML), a
// TUM trajectory (--poses FILE, egoexo-slam's ground truth) and a replay's bookmarks.json
// (issue 23). The first byte picks the reader,
// the rest is the file. Each must read the file or throw InputError with a message: never crash,
// abort, hang, or throw anything else.
//
// Seeds (FuzzSeeds): one good file of each kind. Without libFuzzer, fuzz_driver.cc mutates them
// (ctest fuzz_files_smoke).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bookmarks.h"
#include "config_file.h"
#include "egoexo/common/error.h"
#include "egoexo/slam/calibration.h"
#include "egoexo/slam/trajectory.h"
#include "fuzz_scratch.h"

namespace {

namespace fs = std::filesystem;

const fs::path& File() {
  static const egoexo::fuzz::ScratchPath scratch("egoexo_fuzz_files");
  return scratch.path();
}

std::vector<uint8_t> Seed(uint8_t reader, const std::string& text) {
  std::vector<uint8_t> s{reader};
  s.insert(s.end(), text.begin(), text.end());
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  std::ofstream(File(), std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  try {
    switch (data[0] % 4) {
      case 0: {
        egoexo::server::ServerOptions options;
        egoexo::server::ApplyConfigFile(File().string(), &options);
        break;
      }
      case 1: {
        const auto calibration = egoexo::slam::LoadCalibration(File().string());
        if (!(calibration.K.fx > 0) || calibration.K.width <= 0) __builtin_trap();
        break;
      }
      case 2:
        for (const auto& p : egoexo::slam::ReadTumTrajectory(File().string()))
          if (!std::isfinite(p.t_s)) __builtin_trap();
        break;
      case 3: {
        const egoexo::server::Bookmarks bookmarks(File(), 120.0);
        for (const auto& b : bookmarks.list())
          if (!(b.t_s >= 0 && b.t_s <= 120.0 + 1e-6) || b.label.empty() || b.label.size() > 64)
            __builtin_trap();
        break;
      }
    }
  } catch (const egoexo::InputError&) {
    // A clear refusal: what a bad file gets.
  }
  return 0;
}

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  return {
      Seed(0, R"({"rov": {"scale": 1.0, "rotate_deg": [0, 0, 90]}, "buffer": {"frames": 300},
                  "ground": {"plane.inlier_threshold_u": 0.1}})"),
      Seed(1,
           "%YAML:1.0\nCamera.type: \"PinHole\"\nCamera1.fx: 458.654\nCamera1.fy: 457.296\n"
           "Camera1.cx: 367.215\nCamera1.cy: 248.375\nCamera1.k1: -0.28\nCamera1.k2: 0.07\n"
           "Camera1.p1: 0.0002\nCamera1.p2: 0.00002\nCamera.width: 752\nCamera.height: 480\n"
           "Camera.fps: 20\n"),
      Seed(2,
           "# timestamp tx ty tz qx qy qz qw\n0.0 0 0 0 0 0 0 1\n0.1 0.1 0 0 0 0 0.0499792 "
           "0.9987503\n0.2 0.2 0.01 0 0 0 0.0998334 0.9950042\n"),
      Seed(3, R"({"bookmarks": [{"id": 1, "t_s": 3.5, "label": "descent", "by": "trainer Ana"},
                                {"id": 4, "t_s": 61, "label": "the pipeline", "by": ""}]})"),
  };
}
