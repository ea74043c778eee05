// egoexo-slam: runs the monocular SLAM over a recorded sequence and writes the trajectory.
//
//   egoexo-slam --images DIR|LIST | --video FILE --calib FILE --out traj.txt [options]
//
// Output: TUM rows (timestamp tx ty tz qx qy qz qw, T_world_cam, SLAM units) with the input's
// timestamps, for the frames of the largest map; a per-frame CSV of states on request; a summary.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>

#include "egoexo/common/error.h"
#include "egoexo/common/flags.h"
#include "egoexo/common/parse.h"
#include "egoexo/common/progress.h"
#include "egoexo/slam/calibration.h"
#include "egoexo/slam/image_source.h"
#include "egoexo/slam/slam_system.h"
#include "egoexo/slam/trajectory.h"

namespace {

using namespace egoexo;        // NOLINT
using namespace egoexo::slam;  // NOLINT

constexpr const char* kUsage =
    R"(Usage: egoexo-slam (--images DIR|LIST | --video FILE) --calib FILE --out TRAJ [options]

Monocular SLAM over a recorded sequence; writes the camera trajectory in TUM format.

  --images DIR|LIST  a folder of images (sorted by name; t = index / fps) or a TUM-style list
                     file of "timestamp path" lines such as rgb.txt
  --video FILE       a video file (mp4, mkv, avi)
  --calib FILE       ORB-SLAM3 settings (Camera.fx or Camera1.fx style) or EuRoC sensor.yaml
  --out TRAJ         trajectory output (TUM: t tx ty tz qx qy qz qw, T_world_cam), the frames
                     of the map with the most frames
  --out-maps PREFIX  also every map's frames, one TUM file per map: PREFIX.map0.txt, ... (each
                     map its own frame and scale)
  --fps F            frame rate for a bare folder (default: the calibration's Camera.fps)
  --mask FILE        8-bit image, zero where no features are taken (burnt-in overlays)
  --features N       ORB features per 640x480 image (default 1000, scaled by image area)
  --contrast CLIP    local contrast equalisation (CLAHE) clip limit for dim images, before
                     features are taken (default 2; 0 = never)
  --contrast-cells F equalise an image when at most this fraction of its cells has a strong
                     FAST corner (default 0.2; 1 = every image)
  --no-bridge        no AKAZE gap bridge: a frame tracking cannot place is lost, a restart
                     after a loss is a new map, steps after gaps are not checked
  --live-out TRAJ    also the poses as tracked live, before later bundle adjustment (TUM)
  --states FILE      per-frame CSV: index, t_s, state, map_id, tracked points, keyframe, track ms
  --live             mapping does not hold tracking back (as on a live camera); by default
                     tracking waits for the mapping thread after each keyframe (reproducible)
  --realtime         with --live: frames are given to SLAM at their timestamps, not as fast as
                     they can be read (what a live camera does)
  --max-frames N     stop after N frames
  --quiet            no progress bar
)";

struct Args {
  std::string images, video, calib, out, out_maps, mask, states, live_out;
  double fps = 0;
  int features = 1000;
  double contrast = SlamOptions{}.contrast_clip_limit;
  double contrast_cells = SlamOptions{}.contrast_max_strong_cells;
  long max_frames = -1;
  bool live = false, quiet = false, realtime = false, bridge = true;
};

Args Parse(int argc, char** argv) {
  Args a;
  FlagTable()
      .Help(kUsage)
      .Text("--images", &a.images)
      .Text("--video", &a.video)
      .Text("--calib", &a.calib)
      .Text("--out", &a.out)
      .Text("--out-maps", &a.out_maps)
      .Text("--mask", &a.mask)
      .Text("--states", &a.states)
      .Text("--live-out", &a.live_out)
      .Number("--fps", &a.fps)
      .Int("--features", &a.features, 0, 1000000)
      .Number("--contrast", &a.contrast)
      .Number("--contrast-cells", &a.contrast_cells)
      .Value("--max-frames",
             [&a](const std::string& flag, const std::string& v) {
               a.max_frames = ParseInt(flag, v, -1, 1 << 30);
             })
      .Set("--live", &a.live)
      .Set("--realtime", &a.realtime)
      .Set("--quiet", &a.quiet)
      .Set("--no-bridge", &a.bridge, false)
      .Parse(argc, argv);
  if (a.images.empty() == a.video.empty())
    throw InputError("give one of --images or --video (see --help)");
  if (a.calib.empty()) throw InputError("--calib FILE is required (see --help)");
  if (a.out.empty()) throw InputError("--out TRAJ is required (see --help)");
  if (a.fps < 0) throw InputError("--fps must be > 0");
  return a;
}

int Run(const Args& a) {
  const Calibration calib = LoadCalibration(a.calib);
  const double fps = a.fps > 0 ? a.fps : calib.fps;
  ImageSource source = [&] {
    if (!a.video.empty()) return ImageSource::OpenVideo(a.video, a.fps);
    if (std::filesystem::is_directory(a.images) && !(fps > 0)) {
      throw InputError("'" + a.images +
                       "' is a folder of images: its timestamps need a frame rate; " +
                       "give --fps F, or Camera.fps in '" + a.calib + "'");
    }
    return ImageSource::Open(a.images, fps > 0 ? fps : 0);
  }();
  SlamOptions options;
  options.features = a.features;
  options.contrast_clip_limit = a.contrast;
  options.contrast_max_strong_cells = a.contrast_cells;
  options.mask_path = a.mask;
  options.sync_mapping = !a.live;
  options.bridge_gaps = a.bridge;
  SlamSystem slam(calib, options);
  std::ofstream states;
  if (!a.states.empty()) {
    states.open(a.states);
    if (!states) throw InputError("cannot write --states '" + a.states + "'");
    states << "index,t_s,state,map_id,tracked_points,keyframe,track_ms\n";
  }
  std::fprintf(stderr, "egoexo-slam: %s, %s\n", source.Describe().c_str(),
               calib.Describe().c_str());
  const auto start = std::chrono::steady_clock::now();
  long done = 0, unreadable = 0;
  std::vector<StampedPose> live;
  double first_t_s = -1;
  const long total = a.max_frames > 0 && (source.size_hint() == 0 ||
                                          a.max_frames < static_cast<long>(source.size_hint()))
                         ? a.max_frames
                         : static_cast<long>(source.size_hint());
  for (;;) {
    if (a.max_frames > 0 && done >= a.max_frames) break;
    Expected<SourceFrame> frame = source.Next();
    if (!frame) {
      if (frame.error().code == "end") break;
      std::fprintf(stderr, "\negoexo-slam: skipping: %s\n", frame.error().message.c_str());
      ++unreadable;
      continue;
    }
    CheckImageSize(*frame, calib.K.width, calib.K.height, a.calib);
    if (a.realtime) {
      if (first_t_s < 0) first_t_s = frame->t_s;
      std::this_thread::sleep_until(start +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(frame->t_s - first_t_s)));
    }
    const FrameResult r = slam.Track(frame->image_bgr, frame->t_s);
    ++done;
    if (r.has_pose) live.push_back({r.t_s, r.T_world_cam});
    if (states) {
      states << r.frame_index << ',' << r.t_s << ',' << ToString(r.state) << ',' << r.map_id << ','
             << r.tracked_points << ',' << (r.keyframe ? 1 : 0) << ',' << r.track_ms << '\n';
    }
    if (r.new_map) {
      std::fprintf(stderr, "\negoexo-slam: frame %lu: tracking was lost for good; map %u started\n",
                   static_cast<unsigned long>(r.frame_index), r.map_id);
    }
    if (!a.quiet) {
      PrintProgress(done, total,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                    ToString(r.state));
    }
  }
  if (!a.quiet && total == 0) std::fputc('\n', stderr);
  slam.Flush();
  const std::vector<StampedPose> trajectory = slam.FinalTrajectory();
  WriteTumTrajectory(a.out, trajectory);
  if (!a.live_out.empty()) WriteTumTrajectory(a.live_out, live);
  if (!a.out_maps.empty()) {
    const auto maps = slam.FinalTrajectories();
    for (size_t id = 0; id < maps.size(); ++id) {
      std::string path = a.out_maps;
      path += ".map";
      path += std::to_string(id);
      path += ".txt";
      WriteTumTrajectory(path, maps[id]);
      std::printf("wrote %zu poses of map %zu to %s\n", maps[id].size(), id, path.c_str());
    }
  }
  const SlamStats s = slam.Stats();
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  auto pct = [&](uint64_t n) { return s.frames ? 100.0 * n / s.frames : 0.0; };
  std::printf("frames %lu (%ld unreadable skipped) in %.1f s (%.1f fps)\n",
              static_cast<unsigned long>(s.frames), unreadable, elapsed,
              elapsed > 0 ? done / elapsed : 0);
  std::printf(
      "states: initializing %lu (%.1f %%), tracking %lu (%.1f %%), lost %lu (%.1f %%), relocalized "
      "%lu\n",
      static_cast<unsigned long>(s.initializing), pct(s.initializing),
      static_cast<unsigned long>(s.tracking), pct(s.tracking), static_cast<unsigned long>(s.lost),
      pct(s.lost), static_cast<unsigned long>(s.relocalized));
  const uint64_t after_init = s.frames - s.initializing;
  std::printf("tracked after initialisation: %.1f %%\n",
              after_init ? 100.0 * (s.tracking + s.relocalized) / after_init : 0.0);
  std::printf(
      "maps %lu, keyframes made %lu (culled %lu), local BA runs %lu, median track %.1f ms\n",
      static_cast<unsigned long>(s.maps_started), static_cast<unsigned long>(s.keyframes_made),
      static_cast<unsigned long>(s.keyframes_culled), static_cast<unsigned long>(s.local_ba_runs),
      s.median_track_ms);
  std::printf("contrast equalised (dim images): %lu frames (%.1f %%)\n",
              static_cast<unsigned long>(s.frames_equalised), pct(s.frames_equalised));
  std::printf(
      "gap bridge: %lu frames placed (of %lu tried), %lu tracked steps corrected (after a gap or "
      "a jolt), %lu restarts kept in their map\n",
      static_cast<unsigned long>(s.frames_bridged), static_cast<unsigned long>(s.bridge_attempts),
      static_cast<unsigned long>(s.gap_steps_corrected),
      static_cast<unsigned long>(s.maps_continued));
  std::printf("wrote %zu poses to %s\n", trajectory.size(), a.out.c_str());
  return trajectory.empty() ? 3 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(Parse(argc, argv));
  } catch (const egoexo::InputError& e) {
    std::fprintf(stderr, "egoexo-slam: %s\n", e.what());
    return 1;
  }
}
