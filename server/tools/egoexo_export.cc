// egoexo-export: a recorded dive (egoexo-server --record DIR) in the formats other tools read.
//   egoexo-export DIR --mcap OUT.mcap
// MCAP with Foxglove's well-known schemas (proto/MCAP.md); OUT is never overwritten.
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/common/flags.h"
#include "egoexo/common/progress.h"
#include "mcap_export.h"
#include "recording.h"

namespace {

const char kUsage[] = R"(Usage: egoexo-export DIR --mcap OUT.mcap

Converts a recorded dive (a folder written by egoexo-server --record or the page's rec button)
into an MCAP file that Foxglove opens: the camera's JPEG frames, its calibration, the vehicle's
and camera's poses (/tf), the path, the fused ground tiles, SLAM's tracking state and the ground
metrics. OUT must not exist; it appears only when complete.

  --mcap OUT   the MCAP file to write
)";

int Run(int argc, char** argv) {
  std::string mcap;
  std::vector<std::string> dirs;
  egoexo::FlagTable().Help(kUsage).Text("--mcap", &mcap).Parse(argc, argv, &dirs);
  if (dirs.size() != 1) throw egoexo::InputError("give one recording DIR (see --help)");
  if (mcap.empty()) throw egoexo::InputError("say what to write: --mcap OUT.mcap (see --help)");
  const egoexo::server::Recording rec = egoexo::server::ReadRecording(dirs[0]);
  const auto start = std::chrono::steady_clock::now();
  const auto elapsed_s = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  egoexo::server::McapExportStats stats;
  const auto error = egoexo::server::ExportMcap(rec, mcap, &stats, [&](int done, int total) {
    if (done % 10 == 0 || done == total) egoexo::PrintProgress(done, total, elapsed_s());
  });
  std::fprintf(stderr, "\n");
  if (error) throw egoexo::InputError(*error);
  std::printf("wrote %s: %d frames, %d ground tiles, %llu messages, %.1f MB in %.1f s\n",
              mcap.c_str(), stats.frames, stats.tiles,
              static_cast<unsigned long long>(stats.messages), stats.bytes / 1e6, elapsed_s());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return egoexo::ToolMain("egoexo-export", [&] { return Run(argc, argv); });
}
