#include "options.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string_view>

#include "config_file.h"
#include "egoexo/common/error.h"
#include "egoexo/common/flags.h"
#include "egoexo/common/parse.h"
#include "egoexo/pipeline/live_capture.h"

#ifndef EGOEXO_SOURCE_DIR
#define EGOEXO_SOURCE_DIR "."
#endif

namespace egoexo::server {
namespace {

// A camera on a TurtleBot4's top plate, above the floor (m). Approximate: the paper does not give
// its mount; measure yours and pass --camera-height.
constexpr double kTurtleBot4CameraHeightM = 0.32;

// Every flag of egoexo-server, applied to `o` (UsageText lists them).
FlagTable ServerFlags(ServerOptions* o) {
  FlagTable f;
  f.Set("--help", &o->show_help)
      .Set("-h", &o->show_help)
      .Set("--demo", &o->demo)
      .Value("--seed",
             [o](const std::string& flag, const std::string& v) {
               o->demo_options.dive.world.seabed.seed = ParseInt(flag, v, 0, 1 << 30);
             })
      .Text("--path", &o->demo_options.dive.path)
      .Set("--slam", &o->demo_options.slam)
      .Value("--camera-fps",
             [o](const std::string& flag, const std::string& v) {
               o->demo_options.dive.camera.fps = ParseInt(flag, v, 1, 60);
             })
      .Text("--images", &o->input.images)
      .Text("--video", &o->input.video)
      .Text("--gst", &o->input.gst)
      .Switch("--bluerov2", [o] { o->input.gst = pipeline::BlueRov2Pipeline(5600); })
      .Int("--camera", &o->input.camera_index, 0, 63)
      .Text("--calib", &o->input.calib)
      .Number("--fps", &o->input.fps)
      .Text("--poses", &o->input.poses)
      .Set("--realtime", &o->input.realtime)
      .Value("--map-scale",
             [o](const std::string& flag, const std::string& v) {
               o->input.map_scale_m = ParseNumber(flag, v);
               if (!(o->input.map_scale_m > 0))
                 throw InputError("--map-scale must be > 0 (metres per SLAM unit)");
             })
      .Text("--telemetry", &o->input.telemetry)
      .Value("--telemetry-offset",
             [o](const std::string& flag, const std::string& v) {
               o->input.telemetry_offset_s = ParseNumber(flag, v);
             })
      .Text("--mavlink", &o->input.mavlink)
      .Text("--mavlink2rest", &o->input.mavlink2rest)
      .Int("--mavlink-sysid", &o->input.mavlink_sysid, 0, 255)
      .Number("--camera-height", &o->input.metric.camera_height_m)
      .Switch("--turtlebot4",
              [o] {
                // The paper's second vehicle: a ground robot with a forward USB camera on its
                // top plate, whose height above the floor fixes the scale.
                o->input.metric.camera_height_m = kTurtleBot4CameraHeightM;
                o->source.mount.position_body_m = {0.10, 0.0, kTurtleBot4CameraHeightM};
                o->source.mount.tilt_down_deg = 0.0;
              })
      .Text("--record", &o->record_dir)
      .Text("--record-mcap", &o->record_mcap)
      .Text("--recordings", &o->recordings_dir)
      .Value("--qr",
             [o](const std::string& flag, const std::string& v) {
               if (v != "auto" && v != "observer" && v != "trainer" && v != "pilot" && v != "none")
                 throw InputError(flag + " must be observer, trainer, pilot, none or auto, got '" +
                                  v + "'");
               o->qr = v;
             })
      .Text("--replay", &o->replay_dir)
      // Applied before the other flags (ParseCommandLine), so that they override it.
      .Value("--config", [](const std::string&, const std::string&) {})
      .Text("--rov-model", &o->rov_model)
      .Int("--rov-points", &o->rov_points, 0, 1000000)
      .Number("--rov-scale", &o->rov_file.scale)
      .Text("--bind", &o->network.bind_address)
      .Int("--port", &o->network.port, 0, 65535)
      .Text("--web-root", &o->network.web_root)
      .Text("--tokens", &o->tokens_file)
      .Text("--tls-cert", &o->network.tls_cert_path)
      .Text("--tls-key", &o->network.tls_key_path)
      .Int("--max-clients", &o->network.admission.max_clients, 1, 10000)
      .Number("--hello-timeout", &o->network.admission.hello_timeout_s)
      .Number("--observer-render-share", &o->render_service.observer_render_share)
      .Value("--interactive-scale",
             [o](const std::string& flag, const std::string& v) {
               auto& r = o->render_service.resolution;
               if (v == "auto") {
                 r.mode = ResolutionBudgetOptions::Mode::kAuto;
               } else if (v == "off") {
                 r.mode = ResolutionBudgetOptions::Mode::kOff;
               } else {
                 r.mode = ResolutionBudgetOptions::Mode::kFixed;
                 r.fixed_scale = ParseNumber(flag, v);
               }
             })
      .Int("--observer-cameras", &o->network.observer_limits.max_cameras, 0, 10000)
      .Value("--observer-size",
             [o](const std::string& flag, const std::string& v) {
               int w = 0, h = 0;
               char end = 0;
               if (std::sscanf(v.c_str(), "%dx%d%c", &w, &h, &end) != 2 || w < 16 || h < 16 ||
                   w > 1920 || h > 1080)
                 throw InputError(flag +
                                  " must be WIDTHxHEIGHT within 16x16 and 1920x1080 "
                                  "(e.g. 1280x720), got '" +
                                  v + "'");
               o->network.observer_limits.max_width = w;
               o->network.observer_limits.max_height = h;
             })
      .Int("--observer-fps", &o->network.observer_limits.max_fps, 1, 60)
      .Value("--observer-mbit-s",
             [o](const std::string& flag, const std::string& v) {
               const double mbit_s = ParseNumber(flag, v);
               if (!(mbit_s >= 0 && mbit_s <= 100000))
                 throw InputError(flag +
                                  " must be within [0, 100000] megabits per second "
                                  "(0: no limit), got '" +
                                  v + "'");
               o->network.observer_limits.max_mbit_s = mbit_s;
             })
      .Number("--clearance-m", &o->network.clearance_m)
      .Value("--allow-origin",
             [o](const std::string&, const std::string& origin) {
               o->network.admission.allowed_origins.push_back(origin);
             })
      .Value("--renderer",
             [o](const std::string&, const std::string& name) {
               const auto backend = ParseRendererBackend(name);
               if (!backend)
                 throw InputError("--renderer must be embree or egl, got '" + name + "'");
               o->renderer.backend = *backend;
             })
      .Text("--egl-platform", &o->renderer.egl_platform)
      .Int("--render-threads", &o->renderer.num_threads, 0, 256);
  return f;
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
  --poses truth          draw the demo from the simulator's true poses (default: the paper's
                         pipeline on the simulated camera: our SLAM, with scale and gravity from
                         the simulated telemetry, and the estimate's error against the truth)
  --slam                 with --poses truth: run our SLAM beside the truth, for its state
  --images DIR|LIST      a recorded dive: an image folder (sorted by name; timestamps from
                         --fps, the names (EuRoC) or the calibration's Camera.fps) or a TUM
                         list "t path" (rgb.txt), or a recording (--record DIR) to run its
                         camera frames through the pipeline again
  --video FILE           a recorded dive as a video file (mp4, mkv, avi)
  --gst PIPELINE         a live GStreamer pipeline ending in an appsink
  --bluerov2             the live stream of a BlueROV2: H.264 over RTP on UDP port 5600
  --camera N             a live V4L2 camera (/dev/videoN)
  --calib FILE           the camera's calibration (ORB-SLAM3 settings; pinhole radial-tangential)
  --fps F                frame rate of an image folder, or to override a video's
  --poses FILE           poses from an external SLAM (TUM trajectory, T_world_cam; seconds, or
                         nanoseconds as ORB-SLAM3's EuRoC files) instead of ours; the ground is
                         fused from our ORB points mapped along them (README "Use ORB-SLAM3's
                         trajectory")
  --realtime             feed the frames at their timestamps (default: as fast as SLAM tracks)
  --telemetry FILE       the dive's telemetry: a QGroundControl/MAVProxy .tlog or a CSV
                         (t_s,depth_m,roll_deg,pitch_deg,yaw_deg,altitude_m): world up from the
                         attitude, metres from the altimeter or the depth (docs/TELEMETRY.md)
  --telemetry page       from the pilot's page (its `telemetry` messages; inside Cockpit it
                         forwards the data lake's depth and attitude)
  --telemetry-offset S   telemetry time minus frame time (default: by the timestamps, or the
                         first samples together when the frames' clock starts at 0)
  --mavlink udp:ADDR:PORT  live MAVLink telemetry (ArduSub, BlueOS), e.g. udp:0.0.0.0:14550
  --mavlink2rest URL     live telemetry from BlueOS's mavlink2rest WebSocket, e.g.
                         ws://blueos.local/mavlink2rest/ws/mavlink
  --mavlink-sysid N      the vehicle's MAVLink system id (default 1; 0 = any)
  --camera-height M      a ground robot: its camera's height above the floor fixes the scale
  --turtlebot4           a TurtleBot4 (the paper's ground robot): --camera-height 0.32 and a
                         level camera on its top plate (approximate: measure yours)
  --map-scale M          metres per SLAM unit, overriding the sensors (default: from the
                         telemetry, else SLAM units)
  --record DIR           keep the dive as it is served: camera JPEGs, poses, states, ground
                         (DIR must be new or empty; formats in server/src/recording.h)
  --record-mcap FILE     with --record: the same dive live as MCAP for Foxglove (FILE must be
                         new; complete when the recording stops; proto/MCAP.md)
  --recordings DIR       where the REC button of a pilot's or trainer's page records, a new
                         folder per recording (default: $HOME/egoexo-recordings)
  --replay DIR|FILE.mcap serve a recorded dive (a recording folder, or an MCAP file: ours or
                         another system's, proto/MCAP.md "Replay"); pilots and trainers play,
                         pause, seek, set speed and bookmark it (DIR/bookmarks.json, or
                         FILE.mcap.bookmarks.json)

Network:
  --bind ADDR            IPv4 address to listen on (default 127.0.0.1; 0.0.0.0 = all)
  --port N               HTTP and WebSocket port (default 8080; 0 = any free port)
  --web-root DIR         the web page (default: the source tree's web/)
  --tokens FILE          the pilot's and trainer's tokens (and an observer one) from a JSON
                         file, created with new ones if missing, so URLs survive restarts
  --tls-cert FILE        serve HTTPS and WSS with this PEM certificate (chain) ...
  --tls-key FILE         ... and its private key (docs/SECURITY.md; or a TLS proxy in front)
  --qr ROLE              print that role's URL as a QR code for a phone: observer, trainer,
                         pilot or none (default: the observers' when stdout is a terminal and
                         the server listens beyond loopback)
  --max-clients N        WebSocket clients at once (default 128; 2 of them only for a pilot or
                         a trainer; when all are taken, the oldest one without a hello is closed)
  --hello-timeout S      close a WebSocket that has not said hello within S s (default 10)
  --observer-render-share F  observers' renders take at most this share of the render thread
                         (default 0.5; 1 = no limit); pilot and trainer views go first
  --interactive-scale S  orbit views that move while the render thread is behind are drawn
                         with fewer pixels (each side down to 0.5; observers first), the still
                         frame after at full resolution: auto (default), off, or a fixed scale
                         in (0, 1] for every moving view
  --observer-size WxH    observers' views are scaled down to fit (default 1280x720)
  --observer-fps N       and their frame rate capped (default 15)
  --observer-mbit-s M    frame bandwidth of all observers together, megabits per second,
                         shared evenly (default 24, a class of 20 on one Wi-Fi link; 0 = no
                         limit)
  --clearance-m M        the scene's clearance alarm: the camera less than M metres above the
                         ground (default 0.5; a page may warn earlier with ?clearance=M)
  --observer-cameras N   distinct cameras rendered for observers at once (default 4; 0 = no
                         limit); an observer asking for another gets `busy`, and the page then
                         follows the pilot until one frees
  --allow-origin ORIGIN  also accept browser pages from ORIGIN (e.g. http://blueos.local for
                         Cockpit; repeatable); pages from other origins are refused (they could
                         watch the camera from any page the pilot has open)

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
  render_service.Check();
  demo_options.Check();
  source.Check();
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
  ServerFlags(&o).Parse(argc, argv);
  // The page's protocol module: beside an installed web root, else the source tree's.
  const std::filesystem::path installed =
      std::filesystem::path(o.network.web_root) / ".." / "proto";
  if (std::filesystem::is_directory(installed / "js"))
    o.network.proto_root = (installed / "js").string();
  o.demo = o.input.empty() && o.replay_dir.empty();
  if (o.demo && !o.input.poses.empty()) {
    // In the demo, --poses picks the estimate (slam, the default) or the truth.
    if (o.input.poses != "truth" && o.input.poses != "slam")
      throw InputError("the demo's --poses is slam (the default) or truth, got '" + o.input.poses +
                       "'");
    o.demo_options.truth_poses = o.input.poses == "truth";
    o.input.poses.clear();
  }
  if (o.demo_options.slam && o.demo && !o.demo_options.truth_poses)
    std::fprintf(stderr,
                 "egoexo-server: --slam: the demo runs our SLAM anyway (--poses truth "
                 "draws from the truth)\n");
  if (!o.replay_dir.empty() && !o.input.empty())
    throw InputError("--replay serves a recording: no --images or --video with it");
  if (!o.replay_dir.empty() && !o.record_dir.empty())
    throw InputError("--record keeps a live or file dive, not a replay");
  if (!o.record_mcap.empty() && o.record_dir.empty())
    throw InputError(
        "--record-mcap FILE writes the dive beside --record DIR (the folder is the crash-safe "
        "copy): give --record DIR too");
  if (o.input.empty() && (!o.input.calib.empty() || !o.input.poses.empty() || o.input.realtime))
    throw InputError(
        "--calib, --poses and --realtime need an input: --images, --video, --gst, --bluerov2 or "
        "--camera");
  if (!o.show_help) o.Check();
  return o;
}

}  // namespace egoexo::server
