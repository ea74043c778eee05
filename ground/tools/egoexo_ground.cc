// egoexo-ground: the EgoExo++ ground pipeline over a dive, keyframe by keyframe, with the
// paper's metrics (Eqs. 7-10) per keyframe as CSV and summarised like its Tables 1 and 3.
//
//   egoexo-ground --sim lawnmower|cave [--poses truth|slam] [--flat] --out DIR
//   egoexo-ground --images DIR|LIST --calib FILE --out DIR          (real video: SLAM poses)
//
// On a synthetic dive it also checks the result against the simulator's ground truth: plane
// normals against the true vertical, the fused height against the true seabed, and ground labels
// on points that are not on the floor (cave walls, the ceiling).
#include <Eigen/SVD>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <unordered_map>

#include "egoexo/common/error.h"
#include "egoexo/common/flags.h"
#include "egoexo/common/parse.h"
#include "egoexo/common/progress.h"
#include "egoexo/ground/ground_fusion.h"
#include "egoexo/ground/plane.h"
#include "egoexo/ground/slam_input.h"
#include "egoexo/pipeline/frame_source.h"
#include "egoexo/pipeline/ingest.h"
#include "egoexo/pipeline/pose_source.h"
#include "egoexo/pipeline/scene_world.h"
#include "egoexo/pipeline/telemetry_source.h"
#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/sim/dive.h"
#include "egoexo/sim/output.h"
#include "egoexo/sim/telemetry.h"
#include "egoexo/slam/calibration.h"
#include "egoexo/slam/evaluation.h"
#include "egoexo/slam/external_poses.h"
#include "egoexo/slam/image_source.h"
#include "egoexo/slam/slam_system.h"

namespace {

using namespace egoexo;  // NOLINT

constexpr const char* kUsage =
    R"(Usage: egoexo-ground (--sim PATH | --images DIR|LIST --calib FILE) --out DIR [options]

The EgoExo++ ground surface over a dive: per-keyframe plane, patch and fusion, with the paper's
metrics. Writes DIR/metrics.csv (one row per keyframe), DIR/summary.json, DIR/ground.ply
(the fused cells, coloured; holes left out) and, with SLAM or external poses,
DIR/trajectory.txt (TUM: the poses the ground was fused along); on a synthetic dive,
DIR/truth.txt (TUM: the true T_world_cam of every frame).

  --sim PATH         synthetic dive: lawnmower, cave, hover, dive
  --poses truth|slam|FILE
                     the poses and points: the simulator's (true points at detected corners),
                     our monocular SLAM's (default truth), or an external SLAM's TUM trajectory
                     FILE (T_world_cam; with --sim or --images) with our ORB points mapped along
                     it, its poses held fixed (issue 25)
  --flat             synthetic seabed without relief, ripples or rocks
  --seed N           world seed (default 7)
  --frames K         frames (default 450)
  --fps F            camera frame rate (default 15)
  --every N          truth poses: a keyframe every N frames (default 5)
  --images DIR|LIST  real frames (SLAM poses), with --calib FILE (ORB-SLAM3 settings)
  --mask FILE        with --images: 8-bit image, zero where SLAM takes no features (burnt-in
                     overlays such as a timestamp)
  --out DIR          output folder (created)
  --set NAME=VALUE   a ground option (repeatable), e.g. plane.inlier_threshold_u=0.05;
                     names: ground/include/egoexo/ground/ground_options.h
  --telemetry SRC    with SLAM poses: the metric, level world from the vehicle's telemetry
                     (docs/TELEMETRY.md): "sim" (the synthetic dive's sensors) or a .tlog/CSV
                     file; the ground is then fused in metres, as the server does
  --quiet            no progress bar
)";

struct Args {
  std::string sim_path, poses = "truth", images, calib, mask, out, telemetry;
  bool flat = false, quiet = false;
  uint32_t seed = 7;
  int frames = 450, every = 5;
  double fps = 15;
  ground::GroundOptions options;
};

Args Parse(int argc, char** argv) {
  Args a;
  bool external = false;
  FlagTable()
      .Help(kUsage)
      .Text("--sim", &a.sim_path)
      .Text("--poses", &a.poses)
      .Set("--flat", &a.flat)
      .Value("--seed",
             [&a](const std::string& flag, const std::string& v) {
               a.seed = static_cast<uint32_t>(ParseInt(flag, v, 0, 1 << 30));
             })
      .Int("--frames", &a.frames, 0, 100000000)
      .Number("--fps", &a.fps)
      .Int("--every", &a.every, 0, 100000)
      .Text("--images", &a.images)
      .Text("--calib", &a.calib)
      .Text("--mask", &a.mask)
      .Text("--out", &a.out)
      .Value("--set",
             [&a](const std::string&, const std::string& kv) {
               const size_t eq = kv.find('=');
               if (eq == std::string::npos)
                 throw InputError("--set expects NAME=VALUE, got '" + kv + "'");
               ground::SetOption(&a.options, kv.substr(0, eq), kv.substr(eq + 1));
             })
      .Text("--telemetry", &a.telemetry)
      .Set("--quiet", &a.quiet)
      .Parse(argc, argv);
  if (a.sim_path.empty() == a.images.empty())
    throw InputError("give either --sim PATH or --images DIR|LIST (see --help)");
  if (!a.images.empty() && a.calib.empty()) throw InputError("--images needs --calib FILE");
  if (!a.mask.empty() && a.images.empty()) throw InputError("--mask is for --images");
  external = a.poses != "truth" && a.poses != "slam";
  if (!a.images.empty() && !external) a.poses = "slam";
  if (a.out.empty()) throw InputError("--out DIR is required");
  if (!a.telemetry.empty() && a.poses != "slam")
    throw InputError("--telemetry is for our SLAM's poses (--poses slam or --images)");
  if (a.telemetry == "sim" && a.sim_path.empty())
    throw InputError("--telemetry sim needs --sim PATH");
  if (a.frames < 10) throw InputError("--frames must be >= 10");
  if (a.every < 1) throw InputError("--every must be >= 1");
  if (!(a.fps > 0)) throw InputError("--fps must be > 0");
  a.options.Check();
  return a;
}

// A labelled ground point this far above the true floor is on a wall or the ceiling: the pipe
// (0.24 m) and the rocks (in the height map) are below it, the walls rise from the floor.
constexpr double kOffFloorM = 0.3;

// What the truth says about a synthetic run (metres, degrees).
struct TruthCheck {
  double mean_normal_error_deg = NAN, max_normal_error_deg = NAN;
  double height_rmse_m = NAN, mean_altitude_m = NAN;
  size_t drawn_cells = 0, hole_cells = 0;  // drawn: on the bare floor
  size_t object_cells = 0;                 // drawn over the pipe or the guideline
  double object_rmse_m = NAN;
  size_t ground_labels = 0, off_floor_labels = 0;  // labelled points > kOffFloorM above the floor
  double ate_m = NAN, scale = 1;
};

// Sim(3) from SLAM to the truth whose rotation comes from the camera orientations (the chordal
// mean of R_gt R_est^T), then scale and translation by least squares on the positions. A
// position-only (Umeyama) alignment leaves the roll about a nearly straight path free, which
// would tilt every plane; the orientations fix it.
slam::Sim3 AlignWithOrientations(const std::vector<slam::StampedPose>& gt,
                                 const std::vector<slam::StampedPose>& est, double max_dt_s) {
  const auto pairs = slam::AssociateByTime(gt, est, max_dt_s);
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean_gt = Eigen::Vector3d::Zero(), mean_est = Eigen::Vector3d::Zero();
  for (const auto& [g, e] : pairs) {
    sum += gt[g].T_world_cam.linear() * est[e].T_world_cam.linear().transpose();
    mean_gt += gt[g].T_world_cam.translation();
    mean_est += est[e].T_world_cam.translation();
  }
  mean_gt /= pairs.size();
  mean_est /= pairs.size();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  slam::Sim3 s;
  s.R = svd.matrixU() * D * svd.matrixV().transpose();
  double num = 0, den = 0;
  for (const auto& [g, e] : pairs) {
    const Eigen::Vector3d q = s.R * (est[e].T_world_cam.translation() - mean_est);
    num += q.dot(gt[g].T_world_cam.translation() - mean_gt);
    den += q.squaredNorm();
  }
  s.scale = den > 0 ? num / den : 1;
  s.t = mean_gt - s.scale * (s.R * mean_est);
  return s;
}

void WritePly(const std::string& path, const ground::GroundMap& map) {
  std::vector<ground::GroundMap::CellView> cells;
  for (const auto& c : map.Cells()) {
    if (c.drawn) cells.push_back(c);
  }
  std::ofstream f(path);
  f << "ply\nformat ascii 1.0\ncomment egoexo-ground fused cells (world frame, world units)\n"
    << "element vertex " << cells.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty float std\nend_header\n";
  for (const auto& c : cells) {
    const Eigen::Vector3d p = map.T_world_ground() * Eigen::Vector3d(c.x_g, c.y_g, c.z_g);
    f << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << c.std_u << '\n';
  }
  if (!f) throw InputError("cannot write " + path);
}

int Run(const Args& a) {
  std::filesystem::create_directories(a.out);
  std::ofstream csv(a.out + "/metrics.csv");
  if (!csv) throw InputError("cannot write " + a.out + "/metrics.csv");
  csv << ground::MetricsCsvHeader();
  const ground::GroundOptions& options = a.options;
  std::unique_ptr<sim::DiveSimulator> dive;
  std::unique_ptr<pipeline::FrameSource> frames;
  std::unique_ptr<pipeline::PoseSource> poses;
  slam::Calibration calib;
  if (!a.sim_path.empty()) {
    sim::DiveOptions o;
    o.path = a.sim_path;
    o.world.seabed.seed = a.seed;
    o.camera.fps = a.fps;
    o.render_threads = 0;
    if (a.flat) {
      o.world.seabed.relief_m = 0;
      o.world.seabed.ripple_m = 0;
      o.world.seabed.num_rocks = 0;
      o.world.pipeline = false;
    }
    o.Check();
    dive = std::make_unique<sim::DiveSimulator>(o);
    calib = slam::CalibrationFromCameraModel(dive->camera(), a.fps);
    frames = pipeline::SimulatedFrames(dive.get(), a.frames);
  } else {
    calib = slam::LoadCalibration(a.calib);
    frames = pipeline::RecordingOrFiles(
        a.images, [&] { return slam::ImageSource::Open(a.images, calib.fps); });
  }
  if (a.poses == "slam") {
    slam::SlamOptions so;
    so.sync_mapping = true;
    so.mask_path = a.mask;
    poses = pipeline::SlamPoses(calib, so, /*ground_input=*/true);
  } else if (a.poses != "truth") {
    slam::SlamOptions so;
    so.sync_mapping = true;
    so.mask_path = a.mask;
    poses = pipeline::ExternalPosesMapped(slam::ExternalPoses::Load(a.poses), a.poses,
                                          0.5 / calib.fps, calib, so);
  } else {
    poses = pipeline::TruePoses(dive.get(), a.every);
  }
  slam::SlamSystem* slam_system = poses->slam();
  // The metric world (docs/TELEMETRY.md): the simulator's sensors or a telemetry file, through
  // the camera mount (the simulator's, else the default BlueROV2 nose mount).
  std::unique_ptr<sim::SimulatedTelemetry> sim_telemetry;
  std::unique_ptr<pipeline::TelemetrySource> telemetry;
  std::unique_ptr<pipeline::SceneWorld> world;
  if (a.telemetry == "sim") {
    sim::SimTelemetryOptions t;
    t.seed = a.seed;
    sim_telemetry = std::make_unique<sim::SimulatedTelemetry>(dive->world(), dive->path(), t);
    telemetry = pipeline::SimulatorTelemetry(sim_telemetry.get());
  } else if (!a.telemetry.empty()) {
    telemetry = pipeline::FileTelemetry(a.telemetry, std::nullopt, 1);
  }
  if (telemetry) {
    const sim::CameraOptions mount;
    world = std::make_unique<pipeline::SceneWorld>(
        pipeline::SceneWorldOptions{},
        dive ? dive->T_body_cam() : NoseCameraMount(mount.position_body_m, mount.tilt_down_deg),
        telemetry.get());
  }
  ground::GroundFusion fusion(
      options, [&calib](const Eigen::Vector3d& p_cam) { return calib.Project(p_cam); },
      ground::ImageSize{calib.K.width, calib.K.height});

  std::vector<slam::StampedPose> truth;
  std::unordered_map<uint64_t, Eigen::Vector3d> true_points;  // truth mode: id -> position
  std::vector<ground::FrameMetrics> metrics;  // per keyframe, as Process returned them
  const size_t total = frames->size_hint();
  const auto start = std::chrono::steady_clock::now();
  pipeline::Ingest ingest(frames.get(), poses.get(), calib.K.width, calib.K.height, calib.path);
  for (int k = 0;; ++k) {
    auto step = ingest.Next();
    if (!step) {
      if (step.error().code == "end") break;
      if (step.error().code == "wrong_size") throw InputError(step.error().message);
      std::fprintf(stderr, "\n%s: skipped\n", step.error().message.c_str());
      continue;
    }
    const pipeline::Frame& frame = step.value().frame;
    const pipeline::PoseResult& pose = step.value().pose;
    if (frame.truth) truth.push_back({frame.t_s, frame.truth->T_world_cam});
    const std::optional<ground::GroundInput>& input = pose.ground;
    if (input && !slam_system) {
      for (const ground::GroundPoint& p : input->points) true_points[p.id] = p.p_world;
    }
    const std::string state = proto::ToString(pose.state);
    if (world) {
      for (const auto& in : world->Observe(frame, pose).ground) {
        metrics.push_back(fusion.Process(in));
        csv << ground::MetricsCsvRow(metrics.back());
      }
    } else if (input) {
      metrics.push_back(fusion.Process(*input));  // with its ground labels
      csv << ground::MetricsCsvRow(metrics.back());
    }
    if (!a.quiet) {
      PrintProgress(k + 1, total,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                    state);
    }
  }
  csv.flush();
  if (!csv) throw InputError("cannot write " + a.out + "/metrics.csv");
  WritePly(a.out + "/ground.ply", fusion.map());
  // The trajectory the ground was fused along (TUM, T_world_cam in the pose source's world), to
  // run it again as external poses (--poses FILE).
  if (slam_system)
    slam::WriteTumTrajectory(a.out + "/trajectory.txt", slam_system->FinalTrajectory());
  if (!truth.empty()) slam::WriteTumTrajectory(a.out + "/truth.txt", truth);

  const ground::MetricsSummary s = ground::Summarize(fusion.history());
  TruthCheck check;
  if (dive) {
    // SLAM: into the true world by the Sim(3) that best aligns the trajectory.
    slam::Sim3 to_true;
    std::unordered_map<uint64_t, Eigen::Vector3d> slam_by_id;  // the final map's points
    if (slam_system) {
      auto est = slam_system->FinalTrajectory();
      // In the metric world, the fused ground is in the scene frame: align that to the truth.
      if (world) {
        for (auto& p : est) p.T_world_cam = world->world().ToWorld(p.T_world_cam);
      }
      if (est.size() >= 3) {
        const slam::AteResult ate = slam::ComputeAte(truth, est, 0.5 / a.fps, true);
        check.ate_m = ate.rmse_m;
        to_true = AlignWithOrientations(truth, est, 0.5 / a.fps);
        check.scale = to_true.scale;
      }
      if (const auto map = slam_system->Map())
        for (const auto& p : map->points)
          slam_by_id[p.id] = world ? world->world().ToWorld(p.p_world) : p.p_world;
    }
    const sim::Seabed& seabed = dive->world().seabed();
    // The true surface under (x, y): the first hit of a ray down from just above `z_from` (the
    // seabed with its rocks, and the pipe and the guideline lying on it).
    const auto true_height = [&](double x, double y, double z_from) {
      const Eigen::Vector3f origin(float(x), float(y), float(z_from + 0.5));
      const auto t = dive->renderer().Intersect(origin, -Eigen::Vector3f::UnitZ());
      return t ? z_from + 0.5 - *t : seabed.HeightAt(x, y);
    };
    // Each plane against the true floor's own least-squares plane under the points it labelled.
    const auto position_of = [&](uint64_t id) -> std::optional<Eigen::Vector3d> {
      if (!slam_system) return true_points.at(id);
      if (const auto it = slam_by_id.find(id); it != slam_by_id.end())
        return to_true.Apply(it->second);
      return std::nullopt;
    };
    double sum_n = 0, max_n = 0, sum_alt = 0;
    int n_ok = 0;
    for (const auto& m : metrics) {
      if (!m.success) continue;
      std::vector<Eigen::Vector3d> floor;
      for (uint64_t id : m.ground_ids) {
        if (const auto p = position_of(id)) {
          floor.emplace_back(p->x(), p->y(), seabed.HeightAt(p->x(), p->y()));
          ++check.ground_labels;
          check.off_floor_labels += p->z() - floor.back().z() > kOffFloorM;
        }
      }
      if (floor.size() < 3) continue;
      std::vector<int> all(floor.size());
      for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
      const ground::Plane true_plane =
          ground::FitPlaneLeastSquares(floor, all, Eigen::Vector3d::UnitZ());
      const double e = ground::AngleDeg(to_true.R * m.plane.n, true_plane.n);
      sum_n += e;
      max_n = std::max(max_n, e);
      sum_alt += m.altitude_u * to_true.scale;
      ++n_ok;
    }
    if (n_ok > 0) {
      check.mean_normal_error_deg = sum_n / n_ok;
      check.max_normal_error_deg = max_n;
      check.mean_altitude_m = sum_alt / n_ok;
    }
    // Against the true height map where the floor is bare; cells on the pipe or the guideline
    // (objects on the floor, not in the height map) are counted apart, against what they show.
    double sum_sq = 0, sum_sq_objects = 0;
    for (const auto& c : fusion.map().Cells()) {
      if (!c.drawn) {
        ++check.hole_cells;
        continue;
      }
      const Eigen::Vector3d p =
          to_true.Apply(fusion.map().T_world_ground() * Eigen::Vector3d(c.x_g, c.y_g, c.z_g));
      const double floor = seabed.HeightAt(p.x(), p.y());
      const double surface = true_height(p.x(), p.y(), p.z());
      if (surface - floor > 0.01) {
        sum_sq_objects += std::pow(p.z() - surface, 2);
        ++check.object_cells;
      } else {
        sum_sq += std::pow(p.z() - floor, 2);
        ++check.drawn_cells;
      }
    }
    if (check.drawn_cells > 0) check.height_rmse_m = std::sqrt(sum_sq / check.drawn_cells);
    if (check.object_cells > 0)
      check.object_rmse_m = std::sqrt(sum_sq_objects / check.object_cells);
  }

  std::printf(
      "\n%d keyframes (%s poses): success %.1f %%, inlier fraction %.1f %%, plane RMSE %.4f, "
      "normal drift %.2f deg, altitude drift %.4f (altitude std %.4f), %.1f ms median per "
      "keyframe\n  paper, indoor (Table 1): inliers 99.4 %%, RMSE 0.005, normal drift 4.67 deg, "
      "altitude drift 0.058; caves (Table 3): success 85.8-97.2 %%\n"
      "  fused: %zu tiles, %zu triangles, %.1f MB\n",
      s.frames, a.poses.c_str(), 100 * s.success_rate, 100 * s.inlier_fraction, s.rmse_u,
      s.normal_drift_deg, s.altitude_drift_u, s.altitude_std_u, s.median_ms,
      fusion.map().num_tiles(), fusion.Snapshot()->triangles,
      fusion.map().memory_bytes() / 1048576.0);
  if (dive) {
    std::printf(
        "  truth: normal error (against the true floor under the labelled points) mean %.2f / max "
        "%.2f deg; fused height RMSE %.4f m = %.2f %% of "
        "the %.2f m altitude over %zu floor cells (%zu cells over the pipe, the line or a wall "
        "foot, against that surface: %.4f m), %zu "
        "holes; %zu of %zu ground labels > 0.3 m above the floor (walls, ceiling)%s\n",
        check.mean_normal_error_deg, check.max_normal_error_deg, check.height_rmse_m,
        100 * check.height_rmse_m / check.mean_altitude_m, check.mean_altitude_m, check.drawn_cells,
        check.object_cells, check.object_rmse_m, check.hole_cells, check.off_floor_labels,
        check.ground_labels,
        slam_system ? (" (SLAM ATE " + std::to_string(check.ate_m) + " m)").c_str() : "");
  }
  // NaN (undefined) goes out as null.
  const auto number = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
  };
  nlohmann::json j = {{"keyframes", s.frames},
                      {"poses", a.poses},
                      {"success_rate", number(s.success_rate)},
                      {"inlier_fraction", number(s.inlier_fraction)},
                      {"rmse_u", number(s.rmse_u)},
                      {"normal_drift_deg", number(s.normal_drift_deg)},
                      {"altitude_drift_u", number(s.altitude_drift_u)},
                      {"altitude_std_u", number(s.altitude_std_u)},
                      {"median_ms", number(s.median_ms)},
                      {"tiles", fusion.map().num_tiles()},
                      {"memory_bytes", fusion.map().memory_bytes()}};
  if (dive) {
    j["truth"] = {{"mean_normal_error_deg", number(check.mean_normal_error_deg)},
                  {"max_normal_error_deg", number(check.max_normal_error_deg)},
                  {"height_rmse_m", number(check.height_rmse_m)},
                  {"mean_altitude_m", number(check.mean_altitude_m)},
                  {"object_cells", check.object_cells},
                  {"object_rmse_m", number(check.object_rmse_m)},
                  {"drawn_cells", check.drawn_cells},
                  {"hole_cells", check.hole_cells},
                  {"ground_labels", check.ground_labels},
                  {"off_floor_labels", check.off_floor_labels},
                  {"slam_ate_m", number(check.ate_m)},
                  {"scale_to_truth", number(check.scale)}};
  }
  std::ofstream json(a.out + "/summary.json");
  json << j.dump(2) << "\n";
  if (!json) throw InputError("cannot write " + a.out + "/summary.json");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return egoexo::ToolMain("egoexo-ground", [&] { return Run(Parse(argc, argv)); });
}
