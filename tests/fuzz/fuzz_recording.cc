// Fuzz target for the recording reader (issue 22: a recording is untrusted input). The input is
// split at its NUL bytes into frames.csv, meta.json and ground.csv (the ground's metrics, issue
// 23) of a recording whose frame files exist; ReadRecording must read it or throw InputError, never
// crash, abort or allocate without bound, and what it accepts must be usable (finite poses, the
// camera within its limits).
//
// Seeds (FuzzSeeds): a good recording's two files. Without libFuzzer, fuzz_driver.cc mutates
// them (ctest fuzz_recording_smoke).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/common/transform.h"
#include "egoexo/renderer/jpeg.h"
#include "fuzz_scratch.h"
#include "recording.h"

namespace {

namespace fs = std::filesystem;

const char kMeta[] =
    R"({"format":"egoexo-recording","version":1,"source":"fuzz","camera":{"fx":40,"fy":40,)"
    R"("cx":31.5,"cy":23.5,"width":64,"height":48,"k1":0,"k2":0,"p1":0,"p2":0,"k3":0}})";
const char kFrames[] =
    "number,t_s,pose_valid,tracking_state,file,cam_tx,cam_ty,cam_tz,cam_qx,cam_qy,cam_qz,cam_qw,"
    "body_tx,body_ty,body_tz,body_qx,body_qy,body_qz,body_qw,altitude_m,altitude_source,map_id\n"
    "1,0.1,1,tracking,frames/00000001.jpg,0,0,1,0,0,0,1,0.1,0,1,0,0,0,1,1.5,ground,0\n"
    "2,0.2,1,lost,frames/00000002.jpg,0,0,1,0,0,0.7071068,0.7071068,0,0,1,0,0,0,1,,,1\n";
const char kGround[] =
    "frame,t_s,map_id,points,candidates,success,inliers,inlier_fraction,rmse_u,normal_drift_deg,"
    "altitude_u,altitude_drift_u,ground_points,patch_triangles,cells_updated,tiles_changed,ms,n_x,"
    "n_y,n_z,d\n"
    "1,0.100000,0,120,80,1,70,0.875000,0.010000,nan,1.500000,nan,60,40,30,2,3.000,0,0,1,-0.5\n"
    "2,0.200000,0,110,20,0,0,nan,nan,nan,nan,nan,0,0,0,0,1.500,0,0,1,0\n";

// The recording folder, made once per process: two 64x48 frames.
const fs::path& Folder() {
  static const egoexo::fuzz::ScratchPath scratch("egoexo_fuzz_recording");
  static const bool made = [] {
    const fs::path& d = scratch.path();
    fs::create_directories(d / "frames");
    fs::create_directories(d / "ground");
    egoexo::JpegCodec codec;
    std::vector<uint8_t> jpeg;
    codec.Encode(egoexo::ImageRgb8(64, 48), 80, &jpeg);
    for (const char* name : {"frames/00000001.jpg", "frames/00000002.jpg"})
      std::ofstream(d / name, std::ios::binary)
          .write(reinterpret_cast<const char*>(jpeg.data()),
                 static_cast<std::streamsize>(jpeg.size()));
    return true;
  }();
  (void)made;
  return scratch.path();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const size_t split = input.find('\0');
  const std::string frames = input.substr(0, split);
  const std::string rest = split == std::string::npos ? kMeta : input.substr(split + 1);
  const size_t split2 = rest.find('\0');
  const std::string meta = rest.substr(0, split2);
  const fs::path& dir = Folder();
  std::ofstream(dir / "frames.csv", std::ios::trunc) << frames;
  std::ofstream(dir / "meta.json", std::ios::trunc) << meta;
  std::error_code ec;
  if (split2 == std::string::npos)
    fs::remove(dir / "ground.csv", ec);
  else
    std::ofstream(dir / "ground.csv", std::ios::trunc) << rest.substr(split2 + 1);
  try {
    const egoexo::server::Recording r = egoexo::server::ReadRecording(dir.string());
    if (r.camera.K.width < 16 || r.camera.K.width > 8192 || !(r.camera.K.fx > 0)) __builtin_trap();
    for (const auto& f : r.frames)
      if (!egoexo::IsUsablePose(f.T_world_cam) || !egoexo::IsUsablePose(f.T_world_body))
        __builtin_trap();
    for (size_t i = 0; i < r.ground_metrics.size(); ++i) {
      const auto& m = r.ground_metrics[i];
      if (!std::isfinite(m.t_s) || (i > 0 && m.t_s < r.ground_metrics[i - 1].t_s) ||
          m.inlier_fraction < 0 || m.inlier_fraction > 1)
        __builtin_trap();
    }
  } catch (const egoexo::InputError&) {
    // A clear refusal: what a bad recording gets.
  }
  return 0;
}

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  std::string seed = std::string(kFrames) + '\0' + kMeta;
  std::string with_ground = seed + '\0' + kGround;
  return {std::vector<uint8_t>(seed.begin(), seed.end()),
          std::vector<uint8_t>(with_ground.begin(), with_ground.end()),
          std::vector<uint8_t>(kFrames, kFrames + sizeof(kFrames) - 1)};
}
