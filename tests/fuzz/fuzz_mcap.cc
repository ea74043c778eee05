// Fuzz target for the MCAP replay reader (issue 25: an MCAP is untrusted input). The input is
// written as a file and read by ReadMcapRecording (mcap_reader.cc and mcap_recording.cc under the
// sanitizers); it must be read or refused with InputError, never crash, abort or allocate without
// bound, and what it accepts must be usable: the camera within its limits, finite poses in time
// order, every frame's JPEG readable again.
//
// Seeds (FuzzSeeds): a small dive as egoexo-export writes it (two 64x48 frames, a textured tile,
// metrics), in one chunk and in a chunk per message. Without libFuzzer, fuzz_driver.cc mutates
// them (ctest fuzz_mcap_smoke).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/common/transform.h"
#include "egoexo/renderer/jpeg.h"
#include "fuzz_scratch.h"
#include "mcap_export.h"
#include "mcap_recording.h"
#include "mcap_writer.h"

namespace {

namespace fs = std::filesystem;

const fs::path& File() {
  static const egoexo::fuzz::ScratchPath scratch("egoexo_fuzz_mcap");
  return scratch.path();
}

std::vector<uint8_t> SeedFile(size_t chunk_bytes) {
  using namespace egoexo;
  const fs::path path = File().string() + ".seed";
  fs::remove(path);
  server::McapWriter::Options options;
  options.chunk_bytes = chunk_bytes;
  server::McapWriter w(options);
  if (!w.Open(path.string())) return {};
  CameraModel camera;
  camera.K = {40, 40, 31.5, 23.5, 64, 48};
  server::McapDive dive(&w, camera);
  JpegCodec codec;
  std::vector<uint8_t> jpeg;
  codec.Encode(ImageRgb8(64, 48), 80, &jpeg);
  Mesh tile;
  tile.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  tile.uvs = {{0, 0}, {1, 0}, {0, 1}};
  tile.triangles = {{0, 1, 2}};
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = 2;
  tex->rgb.assign(12, 128);
  tile.texture = tex;
  dive.Tile(0.05, server::TileId(0), tile, Isometry3::Identity());
  for (int i = 0; i < 2; ++i) {
    server::RecordedFrame f;
    f.number = i + 1;
    f.t_s = 0.1 * (i + 1);
    f.pose_valid = true;
    f.tracking_state = proto::SceneTracking::kTracking;
    f.T_world_cam.translation() = Eigen::Vector3d(0.1 * i, 0, 1);
    f.T_world_body = f.T_world_cam;
    dive.Frame(f, std::string_view(reinterpret_cast<const char*>(jpeg.data()), jpeg.size()));
  }
  ground::FrameMetrics m;
  m.t_s = 0.2;
  m.success = true;
  m.inlier_fraction = 0.5;
  dive.Metrics(m);
  dive.Finish();
  w.Close();
  // The seed itself must be accepted whole, or the mutations start from a refusal.
  const server::Recording r = server::ReadMcapRecording(path.string(), Isometry3::Identity());
  if (r.frames.size() != 2 || !r.ground || r.ground_metrics.size() != 1) __builtin_trap();
  std::ifstream in(path, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  fs::remove(path);
  return bytes;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const fs::path& path = File();
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  try {
    const egoexo::server::Recording r =
        egoexo::server::ReadMcapRecording(path.string(), egoexo::Isometry3::Identity());
    if (r.camera.K.width < 16 || r.camera.K.width > 8192 || !(r.camera.K.fx > 0)) __builtin_trap();
    if (r.frames.empty()) __builtin_trap();
    for (size_t i = 0; i < r.frames.size(); ++i) {
      const auto& f = r.frames[i];
      if (!std::isfinite(f.t_s) || (i > 0 && f.t_s < r.frames[i - 1].t_s)) __builtin_trap();
      if (f.pose_valid &&
          (!egoexo::IsUsablePose(f.T_world_cam) || !egoexo::IsUsablePose(f.T_world_body)))
        __builtin_trap();
      // Read again as the replay does; the file has not changed, so it must succeed.
      if (!egoexo::server::McapFrameJpeg(r, f).ok()) __builtin_trap();
    }
  } catch (const egoexo::InputError&) {
    // A clear refusal: what a bad file gets.
  }
  return 0;
}

std::vector<std::vector<uint8_t>> FuzzSeeds() { return {SeedFile(size_t{1} << 20), SeedFile(1)}; }
