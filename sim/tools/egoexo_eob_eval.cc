// egoexo-eob-eval: how far the ROV drawn into a past frame (the EgoExo trailing view) lands from
// where it should, when the poses come from our SLAM instead of the truth (the paper's Figure 5b:
// reprojection error of known reference points against the EOB distance f).
//
// A synthetic dive is rendered and tracked; the SLAM trajectory is aligned to the truth by Sim(3)
// (monocular SLAM has no metric scale of its own: the alignment supplies it, as the ground plane's
// altitude would in the field). The reference points are the ROV model's vertices at its current
// pose; each is projected into the frame f frames back with the true poses and with the SLAM
// poses (docs/ARCHITECTURE.md's EOB equation, calibration included), and the pixel distance is
// reported.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/common/flags.h"
#include "egoexo/common/parse.h"
#include "egoexo/common/progress.h"
#include "egoexo/renderer/eob.h"
#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/sim/dive.h"
#include "egoexo/sim/output.h"
#include "egoexo/slam/evaluation.h"
#include "egoexo/slam/slam_system.h"

namespace {

using namespace egoexo;  // NOLINT

constexpr const char* kUsage = R"(Usage: egoexo-eob-eval [options]

Reprojection error of the ROV drawn into past frames with SLAM poses, against the EOB distance f.

  --path NAME      synthetic dive path: lawnmower (default), cave, hover
  --seed N         world seed (default 7)
  --frames K       frames to track (default 300)
  --fps F          camera frame rate (default 15, the demo camera's)
  --out FILE       CSV: f, pairs, mean/median/p90 px for live and for final poses
)";

struct Args {
  std::string path = "lawnmower", out;
  uint32_t seed = 7;
  int frames = 300;
  double fps = 15;
};

Args Parse(int argc, char** argv) {
  Args a;
  FlagTable()
      .Help(kUsage)
      .Text("--path", &a.path)
      .Value("--seed",
             [&a](const std::string& flag, const std::string& v) {
               a.seed = static_cast<uint32_t>(ParseInt(flag, v, 0, 1 << 30));
             })
      .Int("--frames", &a.frames, 0, 100000000)
      .Number("--fps", &a.fps)
      .Text("--out", &a.out)
      .Parse(argc, argv);
  if (a.frames < 20 || a.frames > 100000) throw InputError("--frames must be in [20, 100000]");
  if (!(a.fps > 0)) throw InputError("--fps must be > 0");
  return a;
}

struct Stats {
  size_t n = 0;
  double mean = 0, median = 0, p90 = 0;
};

Stats Summarise(std::vector<double> e) {
  Stats s;
  s.n = e.size();
  if (e.empty()) return s;
  std::sort(e.begin(), e.end());
  for (double v : e) s.mean += v / e.size();
  s.median = e[e.size() / 2];
  s.p90 = e[e.size() * 9 / 10];
  return s;
}

int Run(const Args& a) {
  sim::DiveOptions o;
  o.path = a.path;
  o.world.seabed.seed = a.seed;
  o.camera.fps = a.fps;
  o.render_threads = 0;
  o.Check();
  sim::DiveSimulator dive(o);
  const CameraModel camera = dive.camera();
  const Isometry3 T_body_cam = dive.T_body_cam();
  slam::SlamOptions options;
  options.sync_mapping = true;
  slam::SlamSystem slam(slam::CalibrationFromCameraModel(camera, a.fps), options);

  std::vector<slam::StampedPose> truth, live;
  std::vector<bool> live_ok;
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < a.frames; ++k) {
    const sim::DiveFrame f = dive.Render(k);
    const cv::Mat bgr = sim::ToBgr(f.image);
    const slam::FrameResult r = slam.Track(bgr, f.t_s);
    truth.push_back({f.t_s, f.T_world_cam});
    live.push_back({f.t_s, r.T_world_cam});
    live_ok.push_back(r.has_pose);
    PrintProgress(k + 1, a.frames,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                  slam::ToString(r.state));
  }
  // Final (bundle-adjusted) poses by timestamp, and the live ones that had a pose.
  const std::vector<slam::StampedPose> final_poses = slam.FinalTrajectory();
  std::vector<slam::StampedPose> live_tracked;
  for (size_t k = 0; k < live.size(); ++k) {
    if (live_ok[k]) live_tracked.push_back(live[k]);
  }
  struct Track {
    const char* name;
    std::vector<std::optional<Isometry3>> T_world_cam;  // per frame, in the true world
    double ate_m = 0;
  };
  auto aligned = [&](const char* name, const std::vector<slam::StampedPose>& est) {
    Track t{name, std::vector<std::optional<Isometry3>>(truth.size()), 0};
    const slam::AteResult ate = slam::ComputeAte(truth, est, 0.5 / a.fps, true);
    t.ate_m = ate.rmse_m;
    const slam::Sim3& s = ate.alignment;
    for (const auto& [gi, ei] : slam::AssociateByTime(truth, est, 0.5 / a.fps)) {
      Isometry3 T = Isometry3::Identity();
      T.linear() = s.R * est[ei].T_world_cam.linear();
      T.translation() = s.Apply(est[ei].T_world_cam.translation());
      t.T_world_cam[gi] = T;
    }
    return t;
  };
  const std::vector<Track> tracks = {aligned("live", live_tracked), aligned("final", final_poses)};

  // Reference points: every 8th vertex of the procedural ROV (body frame, metres).
  const RovModel rov = MakeProceduralRov();
  std::vector<Eigen::Vector3d> p_body;
  for (size_t i = 0; i < rov.mesh->positions.size(); i += 8) {
    p_body.push_back(rov.mesh->positions[i].cast<double>());
  }
  const Isometry3 T_cam_body = T_body_cam.inverse();
  const std::vector<int> distances = {0, 1, 2, 5, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100};
  std::ofstream csv;
  if (!a.out.empty()) {
    csv.open(a.out);
    if (!csv) throw InputError("cannot write --out '" + a.out + "'");
    csv << "f,pairs,live_mean_px,live_median_px,live_p90_px,final_mean_px,final_median_px,"
           "final_p90_px\n";
  }
  std::printf("\n%s dive, seed %u, %d frames at %.0f fps; ATE live %.4f m, final %.4f m\n",
              a.path.c_str(), a.seed, a.frames, a.fps, tracks[0].ate_m, tracks[1].ate_m);
  std::printf("| f | pairs | live mean / median / p90 px | final mean / median / p90 px |\n");
  std::printf("| --- | --- | --- | --- |\n");
  for (int f : distances) {
    std::vector<double> err[2];
    for (size_t k = static_cast<size_t>(f); k < truth.size(); ++k) {
      const size_t r = k - f;
      const Isometry3 T_wb_true = truth[k].T_world_cam * T_cam_body;
      for (int t = 0; t < 2; ++t) {
        if (!tracks[t].T_world_cam[k] || !tracks[t].T_world_cam[r]) continue;
        const Isometry3 T_wb_est = *tracks[t].T_world_cam[k] * T_cam_body;
        for (const Eigen::Vector3d& p : p_body) {
          const auto u_true = ProjectIntoPastFrame(camera, truth[r].T_world_cam, T_wb_true, p);
          const auto u_est = ProjectIntoPastFrame(camera, *tracks[t].T_world_cam[r], T_wb_est, p);
          if (!u_true || !u_est || !camera.K.Contains(*u_true)) continue;
          err[t].push_back((*u_est - *u_true).norm());
        }
      }
    }
    const Stats l = Summarise(err[0]), fi = Summarise(err[1]);
    std::printf("| %d | %zu | %.2f / %.2f / %.2f | %.2f / %.2f / %.2f |\n", f, l.n, l.mean,
                l.median, l.p90, fi.mean, fi.median, fi.p90);
    if (csv) {
      csv << f << ',' << l.n << ',' << l.mean << ',' << l.median << ',' << l.p90 << ',' << fi.mean
          << ',' << fi.median << ',' << fi.p90 << '\n';
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(Parse(argc, argv));
  } catch (const egoexo::InputError& e) {
    std::fprintf(stderr, "egoexo-eob-eval: %s\n", e.what());
    return 1;
  }
}
