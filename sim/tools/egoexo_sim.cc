// egoexo-sim: writes a synthetic dive to a folder, with its ground truth.
//   egoexo-sim --path lawnmower --seed 7 --frames 300 --out /tmp/dive
// Output (all plain formats, documented in sim/README.md):
//   frames/NNNNNN.png   the egocentric frames
//   rgb.txt             "timestamp frames/NNNNNN.png" per frame (TUM list)
//   calib.yaml          ORB-SLAM3 settings (Camera.fx ... Camera.width)
//   groundtruth.txt     TUM "timestamp tx ty tz qx qy qz qw", T_world_cam
//   frames.csv          index, t_s, altitude_m (camera above the seabed)
//   heightmap.yaml      the true seabed heights (OpenCV FileStorage)
//   telemetry.csv, telemetry.tlog, telemetry_truth.csv   with --telemetry (sim/README.md)
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <string>

#include "egoexo/common/error.h"
#include "egoexo/common/flags.h"
#include "egoexo/common/parse.h"
#include "egoexo/common/progress.h"
#include "egoexo/sim/dive.h"
#include "egoexo/sim/output.h"
#include "egoexo/sim/telemetry.h"
#include "egoexo/slam/trajectory.h"
#include "egoexo/telemetry/attitude.h"

namespace fs = std::filesystem;
using egoexo::FlagTable;
using egoexo::InputError;
using egoexo::ParseInt;

namespace {

const char kUsage[] = R"(Usage: egoexo-sim --out DIR [options]

Renders the ROV camera's view of a synthetic dive, with its ground truth.

  --out DIR            output folder (created; must be empty unless --overwrite)
  --path NAME          lawnmower (default), cave, hover, dive
  --seed N             world seed (default 7)
  --frames K           number of frames (default 300)
  --width W --height H image size (default 640x480)
  --fps F              frame rate (default 30)
  --hfov DEG           horizontal field of view (default 80)
  --k1 --k2 --p1 --p2  radial-tangential distortion (default 0)
  --no-lamps --no-water --no-vignetting --no-noise   switch off parts of the image formation
  --threads N          render threads (default 0 = all cores)
  --overwrite          write into a non-empty DIR
  --video FILE         also write the frames as a video (Motion JPEG in .avi, OpenCV's own
                       writer; quality 100), at the frame rate
  --telemetry          also write the vehicle's telemetry at 10 Hz: telemetry.csv (dive time,
                       like rgb.txt), telemetry.tlog (MAVLink 2 as ArduSub sends it, UNIX time
                       from --start-unix) and telemetry_truth.csv (the true values)
  --start-unix S       the tlog's clock at the first frame (default 1767225600, 2026-01-01)
  --telemetry-seed N   the sensors' noise (default 1)
)";

struct Args {
  egoexo::sim::DiveOptions dive;
  std::string out;
  int frames = 300;
  bool overwrite = false;
  std::string video;
  bool telemetry = false;
  double start_unix_s = 1767225600.0;
  egoexo::sim::SimTelemetryOptions telemetry_options;
};

Args Parse(int argc, char** argv) {
  Args a;
  a.dive.render_threads = 0;
  auto& cam = a.dive.camera;
  auto& im = a.dive.image;
  FlagTable()
      .Help(kUsage)
      .Text("--out", &a.out)
      .Text("--path", &a.dive.path)
      .Value("--seed",
             [&a](const std::string& flag, const std::string& v) {
               a.dive.world.seabed.seed = static_cast<uint32_t>(ParseInt(flag, v, 0, 1 << 30));
             })
      .Int("--frames", &a.frames, 1, 1000000)
      .Int("--width", &cam.width, 16, 8192)
      .Int("--height", &cam.height, 16, 8192)
      .Number("--fps", &cam.fps)
      .Number("--hfov", &cam.hfov_deg)
      .Number("--k1", &cam.distortion.k1)
      .Number("--k2", &cam.distortion.k2)
      .Number("--p1", &cam.distortion.p1)
      .Number("--p2", &cam.distortion.p2)
      .Set("--no-lamps", &im.lamps, false)
      .Set("--no-water", &im.water, false)
      .Set("--no-vignetting", &im.vignetting, false)
      .Set("--no-noise", &im.noise, false)
      .Int("--threads", &a.dive.render_threads, 0, 256)
      .Set("--overwrite", &a.overwrite)
      .Text("--video", &a.video)
      .Set("--telemetry", &a.telemetry)
      .Number("--start-unix", &a.start_unix_s)
      .Value("--telemetry-seed",
             [&a](const std::string& flag, const std::string& v) {
               a.telemetry_options.seed = static_cast<uint32_t>(ParseInt(flag, v, 0, 1 << 30));
             })
      .Parse(argc, argv);
  if (a.out.empty()) throw InputError("--out DIR is required (see --help)");
  if (a.frames < 1 || a.frames > 1000000) throw InputError("--frames must be within [1, 1000000]");
  a.dive.Check();
  return a;
}

// The sensors over the frames' time span, in both formats, and the truth beside them.
void WriteTelemetry(const Args& a, const egoexo::sim::DiveSimulator& sim, double end_s) {
  const egoexo::sim::SimulatedTelemetry telemetry(sim.world(), sim.path(), a.telemetry_options);
  const auto rows = telemetry.Series(0, end_s);
  const fs::path out(a.out);
  std::ofstream(out / "telemetry.csv") << egoexo::telemetry::TelemetryCsv(rows);
  const auto tlog = egoexo::telemetry::TelemetryTlog(telemetry.Series(0, end_s, a.start_unix_s));
  std::ofstream(out / "telemetry.tlog", std::ios::binary)
      .write(reinterpret_cast<const char*>(tlog.data()), static_cast<std::streamsize>(tlog.size()));
  std::ofstream truth(out / "telemetry_truth.csv");
  truth << "t_s,depth_m,roll_deg,pitch_deg,yaw_deg,range_m\n";
  for (const auto& row : rows) {
    egoexo::sim::TelemetryTruth t;
    telemetry.At(row.t_s, &t);
    const auto e = egoexo::telemetry::NedEulerFromR_world_body(t.R_world_body);
    char line[160];
    std::snprintf(line, sizeof(line), "%.6f,%.4f,%.4f,%.4f,%.4f,%.4f\n", t.t_s, t.depth_m,
                  e.roll_rad * 180 / M_PI, e.pitch_rad * 180 / M_PI, e.yaw_rad * 180 / M_PI,
                  t.range_m);
    truth << line;
  }
  if (!truth) throw InputError("error writing the telemetry into '" + a.out + "'");
  std::fprintf(stderr, "wrote %zu telemetry samples (CSV, tlog and truth)\n", rows.size());
}

int Run(const Args& a) {
  if (fs::exists(a.out) && !fs::is_directory(a.out))
    throw InputError("--out '" + a.out + "' is a file");
  if (fs::is_directory(a.out) && !fs::is_empty(a.out) && !a.overwrite) {
    throw InputError("--out '" + a.out + "' is not empty (use --overwrite to write into it)");
  }
  fs::create_directories(fs::path(a.out) / "frames");
  std::fprintf(stderr, "building the world (seed %u, path %s)...\n", a.dive.world.seabed.seed,
               a.dive.path.c_str());
  egoexo::sim::DiveSimulator sim(a.dive);
  egoexo::sim::WriteCalibration((fs::path(a.out) / "calib.yaml").string(), sim.camera(),
                                a.dive.camera.fps);
  egoexo::sim::WriteHeightMap((fs::path(a.out) / "heightmap.yaml").string(), sim.world().seabed());

  std::ofstream rgb(fs::path(a.out) / "rgb.txt");
  std::ofstream csv(fs::path(a.out) / "frames.csv");
  rgb << "# timestamp filename\n";
  csv << "index,t_s,altitude_m\n";
  std::vector<egoexo::slam::StampedPose> poses;
  const auto start = std::chrono::steady_clock::now();
  std::vector<int> png_params{cv::IMWRITE_PNG_COMPRESSION, 1};
  cv::VideoWriter video;
  if (!a.video.empty()) {
    video.open(a.video, cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
               a.dive.camera.fps, cv::Size(a.dive.camera.width, a.dive.camera.height));
    if (!video.isOpened()) throw InputError("cannot write the video '" + a.video + "'");
    video.set(cv::VIDEOWRITER_PROP_QUALITY, 100);
  }
  for (int k = 0; k < a.frames; ++k) {
    const egoexo::sim::DiveFrame f = sim.Render(k);
    char name[32];
    std::snprintf(name, sizeof(name), "frames/%06d.png", k);
    const cv::Mat bgr = egoexo::sim::ToBgr(f.image);
    const std::string path = (fs::path(a.out) / name).string();
    if (!cv::imwrite(path, bgr, png_params)) throw InputError("cannot write '" + path + "'");
    if (video.isOpened()) video.write(bgr);
    char line[128];
    std::snprintf(line, sizeof(line), "%.6f %s\n", f.t_s, name);
    rgb << line;
    std::snprintf(line, sizeof(line), "%d,%.6f,%.6f\n", k, f.t_s, f.altitude_m);
    csv << line;
    poses.push_back({f.t_s, f.T_world_cam});
    egoexo::PrintProgress(
        k + 1, a.frames,
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  egoexo::slam::WriteTumTrajectory((fs::path(a.out) / "groundtruth.txt").string(), poses);
  if (!rgb || !csv) throw InputError("error writing into '" + a.out + "'");
  if (a.telemetry) WriteTelemetry(a, sim, (a.frames - 1) / a.dive.camera.fps);
  std::fprintf(stderr, "wrote %d frames to %s\n", a.frames, a.out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(Parse(argc, argv));
  } catch (const InputError& e) {
    std::fprintf(stderr, "egoexo-sim: error: %s\n", e.what());
    return 2;
  } catch (const fs::filesystem_error& e) {
    std::fprintf(stderr, "egoexo-sim: error: %s\n", e.what());
    return 2;
  }
}
