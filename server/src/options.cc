#include "options.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string_view>

#include "config_file.h"
#include "egoexo/common/error.h"
#include "egoexo/pipeline/live_capture.h"

#ifndef EGOEXO_SOURCE_DIR
#define EGOEXO_SOURCE_DIR "."
#endif

namespace egoexo::server {
namespace {

int ParseInt(std::string_view flag, const std::string& value, int lo, int hi) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(value.c_str(), &end, 10);
  if (value.empty() || *end != '\0' || errno != 0 || v < lo || v > hi) {
    throw InputError(std::string(flag) + " expects an integer within [" + std::to_string(lo) +
                     ", " + std::to_string(hi) + "], got '" + value + "'");
  }
  return static_cast<int>(v);
}

double ParseDouble(std::string_view flag, const std::string& value) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || *end != '\0' || !std::isfinite(v)) {
    throw InputError(std::string(flag) + " expects a number, got '" + value + "'");
  }
  return v;
}

}  // namespace

std::string UsageText() {
  return R"(Usage: egoexo-server [--demo] [options]

Serves third-person views of an ROV dive to browsers: open the URL it prints.

Input:
  --demo                 embedded synthetic dive (default; needs no files)
  --seed N               seed of the synthetic world (default 7)
  --path NAME            the ROV's path: lawnmower (default), cave, hover, dive
  --camera-fps N         frame rate of the ROV's synthetic camera (default 15)
  --slam                 run the monocular SLAM on the camera frames and report its state and
                         map in the scene (the views still use the dive's true poses)
  --images DIR|LIST      a recorded dive: an image folder (sorted by name; timestamps from
                         --fps, the names (EuRoC) or the calibration's Camera.fps) or a TUM
                         list "t path" (rgb.txt)
  --video FILE           a recorded dive as a video file (mp4, mkv, avi)
  --gst PIPELINE         a live GStreamer pipeline ending in an appsink
  --bluerov2             the live stream of a BlueROV2: H.264 over RTP on UDP port 5600
  --camera N             a live V4L2 camera (/dev/videoN)
  --calib FILE           the camera's calibration (ORB-SLAM3 settings; pinhole radial-tangential)
  --fps F                frame rate of an image folder, or to override a video's
  --poses FILE           poses from an external SLAM (TUM trajectory, T_world_cam) instead of
                         ours (no ground then: it needs map points)
  --realtime             feed the frames at their timestamps (default: as fast as SLAM tracks)
  --map-scale M          metres per SLAM unit (monocular SLAM has no scale; default 1)
  --record DIR           keep the dive as it is served: camera JPEGs, poses, states, ground
                         (DIR must be new or empty; formats in server/src/recording.h)
  --replay DIR           serve a recorded dive; pilots and trainers play, pause, seek, set speed

Network:
  --bind ADDR            IPv4 address to listen on (default 127.0.0.1; 0.0.0.0 = all)
  --port N               HTTP and WebSocket port (default 8080; 0 = any free port)
  --web-root DIR         the web page (default: the source tree's web/)
  --max-clients N        WebSocket clients at once (default 128)

Vehicle:
  --rov-model FILE       the ROV's mesh (glTF/GLB, DAE, OBJ, STL, PLY; default: procedural)
  --rov-scale S          file units to metres (default 1)
  --rov-points N         draw the ROV as N sampled points in the trailing view (the paper:
                         10000; default 0, the solid model)
  --config FILE          JSON settings: rov (model, scale, rotate_deg, camera mount), buffer
                         (see server/src/config_file.h)

Rendering:
  --renderer NAME        embree (ray tracing on the CPU, the default) or egl (OpenGL ES through a
                         headless EGL context: a GPU's driver if there is one, else Mesa's
                         llvmpipe on the CPU; falls back to embree, saying why, if EGL fails)
  --egl-platform P       auto (a GPU's EGL device if any, else surfaceless), device or
                         surfaceless (default auto)
  --render-threads N     render threads (default 0 = all cores): Embree's tiles, or llvmpipe's
                         rasterizer threads

  --help                 this text
)";
}

void ServerOptions::Check() const {
  network.Check();
  renderer.Check();
  demo_options.Check();
  input.Check();
  rov_file.Check();
  if (!rov_model.empty() && !std::filesystem::is_regular_file(rov_model)) {
    throw InputError("--rov-model '" + rov_model + "' does not exist");
  }
}

ServerOptions ParseCommandLine(int argc, char** argv) {
  ServerOptions o;
  o.network.web_root = std::string(EGOEXO_SOURCE_DIR) + "/web";
  o.network.proto_root = std::string(EGOEXO_SOURCE_DIR) + "/proto/js";
  // The config file first: flags on the command line override what it says.
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string_view(argv[i]) == "--config") o.config_file = argv[i + 1];
  }
  if (!o.config_file.empty()) ApplyConfigFile(o.config_file, &o);
  for (int i = 1; i < argc; ++i) {
    const std::string_view flag = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw InputError(std::string(flag) + " needs a value (see --help)");
      return argv[++i];
    };
    if (flag == "--help" || flag == "-h")
      o.show_help = true;
    else if (flag == "--demo")
      o.demo = true;
    else if (flag == "--seed")
      o.demo_options.dive.world.seabed.seed = ParseInt(flag, value(), 0, 1 << 30);
    else if (flag == "--path")
      o.demo_options.dive.path = value();
    else if (flag == "--slam")
      o.demo_options.slam = true;
    else if (flag == "--camera-fps")
      o.demo_options.dive.camera.fps = ParseInt(flag, value(), 1, 60);
    else if (flag == "--images")
      o.input.images = value();
    else if (flag == "--video")
      o.input.video = value();
    else if (flag == "--gst")
      o.input.gst = value();
    else if (flag == "--bluerov2")
      o.input.gst = pipeline::BlueRov2Pipeline(5600);
    else if (flag == "--camera")
      o.input.camera_index = ParseInt(flag, value(), 0, 63);
    else if (flag == "--calib")
      o.input.calib = value();
    else if (flag == "--fps")
      o.input.fps = ParseDouble(flag, value());
    else if (flag == "--poses")
      o.input.poses = value();
    else if (flag == "--realtime")
      o.input.realtime = true;
    else if (flag == "--map-scale")
      o.input.map_scale_m = ParseDouble(flag, value());
    else if (flag == "--record")
      o.record_dir = value();
    else if (flag == "--replay")
      o.replay_dir = value();
    else if (flag == "--config")
      value();  // applied before the other flags, so that they override it
    else if (flag == "--rov-model")
      o.rov_model = value();
    else if (flag == "--rov-points")
      o.rov_points = ParseInt(flag, value(), 0, 1000000);
    else if (flag == "--rov-scale")
      o.rov_file.scale = ParseDouble(flag, value());
    else if (flag == "--bind")
      o.network.bind_address = value();
    else if (flag == "--port")
      o.network.port = ParseInt(flag, value(), 0, 65535);
    else if (flag == "--web-root")
      o.network.web_root = value();
    else if (flag == "--max-clients")
      o.network.max_clients = ParseInt(flag, value(), 1, 10000);
    else if (flag == "--renderer") {
      const std::string name = value();
      const auto backend = ParseRendererBackend(name);
      if (!backend) throw InputError("--renderer must be embree or egl, got '" + name + "'");
      o.renderer.backend = *backend;
    } else if (flag == "--egl-platform")
      o.renderer.egl_platform = value();
    else if (flag == "--render-threads")
      o.renderer.num_threads = ParseInt(flag, value(), 0, 256);
    else
      throw InputError("unknown option '" + std::string(flag) + "' (see --help)");
  }
  // The page's protocol module: beside an installed web root, else the source tree's.
  const std::filesystem::path installed =
      std::filesystem::path(o.network.web_root) / ".." / "proto";
  if (std::filesystem::is_directory(installed / "js"))
    o.network.proto_root = (installed / "js").string();
  o.demo = o.input.empty() && o.replay_dir.empty();
  if (!o.replay_dir.empty() && !o.input.empty())
    throw InputError("--replay serves a recording: no --images or --video with it");
  if (!o.replay_dir.empty() && !o.record_dir.empty())
    throw InputError("--record keeps a live or file dive, not a replay");
  if (o.input.empty() && (!o.input.calib.empty() || !o.input.poses.empty() || o.input.realtime))
    throw InputError(
        "--calib, --poses and --realtime need an input: --images, --video, --gst, --bluerov2 or "
        "--camera");
  if (!o.show_help) o.Check();
  return o;
}

}  // namespace egoexo::server
