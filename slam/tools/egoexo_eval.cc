// egoexo-eval: trajectory error of an estimate against ground truth (TUM files).
//   egoexo-eval ate GT EST [--max-dt S] [--se3] [--json]
//   egoexo-eval ate GT EST [EST...] --split-gaps S [--min-poses N] [--max-dt S] [--se3] [--json]
//   egoexo-eval rpe GT EST [--delta N] [--max-dt S] [--json]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/common/flags.h"
#include "egoexo/common/parse.h"
#include "egoexo/slam/evaluation.h"
#include "egoexo/slam/trajectory.h"

namespace {

constexpr const char* kUsage =
    "usage: egoexo-eval ate GT EST [--max-dt S] [--se3] [--json]\n"
    "       egoexo-eval ate GT EST [EST...] --split-gaps S [--min-poses N] [--max-dt S] [--se3]\n"
    "                   [--json]\n"
    "       egoexo-eval rpe GT EST [--delta N] [--max-dt S] [--json]\n"
    "GT, EST: TUM trajectories 'timestamp tx ty tz qx qy qz qw' (T_world_cam).\n"
    "  --max-dt S  largest timestamp difference of an associated pair, seconds (0.02)\n"
    "  --se3       rigid alignment, no scale (ATE; default: Sim(3))\n"
    "  --split-gaps S  ATE per stretch of the ground truth between gaps longer than S seconds,\n"
    "              each aligned on its own (ground truth not to be trusted across its gaps);\n"
    "              several EST (one per SLAM map: egoexo-slam --out-maps) are pooled;\n"
    "              exit status 3 when no stretch has enough poses\n"
    "  --min-poses N   stretches with fewer associated poses are left out (10)\n"
    "  --delta N   RPE over poses N matched frames apart (1)\n"
    "  --json      one JSON object on stdout\n";

struct Args {
  std::string command, gt_path, est_path;
  std::vector<std::string> more_est_paths;  // with --split-gaps only
  double max_dt_s = 0.02;
  bool se3 = false;
  bool json = false;
  int delta = 1;
  double split_gaps_s = 0;  // 0: one alignment over everything
  int min_poses = 10;
  bool min_poses_given = false;
};

// Throws InputError naming what is wrong (main then prints it with the usage).
void ParseArgs(int argc, char** argv, Args* args) {
  std::vector<std::string> words;
  egoexo::FlagTable()
      .Value("--max-dt",
             [&](const std::string& flag, const std::string& v) {
               args->max_dt_s = egoexo::ParseNumber(flag, v);
               if (args->max_dt_s < 0) throw egoexo::InputError(flag + " must be >= 0");
             })
      .Int("--delta", &args->delta, 1, 1 << 30)
      .Value("--split-gaps",
             [&](const std::string& flag, const std::string& v) {
               args->split_gaps_s = egoexo::ParseNumber(flag, v);
               if (!(args->split_gaps_s > 0)) throw egoexo::InputError(flag + " must be > 0");
             })
      .Value("--min-poses",
             [&](const std::string& flag, const std::string& v) {
               args->min_poses = egoexo::ParseInt(flag, v, 3, 1 << 30);
               args->min_poses_given = true;
             })
      .Set("--se3", &args->se3)
      .Set("--json", &args->json)
      .Parse(argc, argv, &words);
  if (words.size() < 3) throw egoexo::InputError("give ate|rpe GT EST");
  args->command = words[0];
  if (args->command != "ate" && args->command != "rpe")
    throw egoexo::InputError("unknown command '" + args->command + "': ate or rpe");
  args->gt_path = words[1];
  args->est_path = words[2];
  args->more_est_paths.assign(words.begin() + 3, words.end());
  if (args->command == "rpe" && (args->se3 || args->split_gaps_s > 0 || args->min_poses_given))
    throw egoexo::InputError("--se3, --split-gaps and --min-poses are for 'ate'");
  if (args->command == "ate" && args->delta != 1) throw egoexo::InputError("--delta is for 'rpe'");
  // Several estimates only make sense stretch by stretch (each is aligned on its own).
  if (!args->more_est_paths.empty() && args->split_gaps_s <= 0)
    throw egoexo::InputError("several estimates are for 'ate ... --split-gaps S'");
  if (args->min_poses_given && args->split_gaps_s <= 0)
    throw egoexo::InputError("--min-poses is for --split-gaps S");
}

// ATE per stretch between the ground truth's gaps, and the stretches pooled: RMSE over all
// their poses (each aligned with its own stretch), path length summed.
int RunStretches(const Args& args, const std::vector<egoexo::slam::StampedPose>& gt) {
  std::vector<std::string> paths{args.est_path};
  paths.insert(paths.end(), args.more_est_paths.begin(), args.more_est_paths.end());
  std::vector<std::pair<std::string, egoexo::slam::StretchAte>> stretches;  // (estimate, ATE)
  for (const std::string& path : paths) {
    const auto est = egoexo::slam::ReadTumTrajectory(path);
    try {
      const auto found = egoexo::slam::ComputeAteByStretch(
          gt, est, args.split_gaps_s, args.min_poses, args.max_dt_s, !args.se3);
      for (const auto& f : found) stretches.emplace_back(path, f);
    } catch (const egoexo::InputError& e) {
      throw egoexo::InputError(path + " vs " + args.gt_path + ": " + e.what());
    }
  }
  std::stable_sort(stretches.begin(), stretches.end(), [](const auto& a, const auto& b) {
    return a.second.t_begin_s < b.second.t_begin_s;
  });
  size_t poses = 0;
  double sum_sq = 0, length = 0;
  nlohmann::json list = nlohmann::json::array();
  for (const auto& [path, s] : stretches) {
    poses += s.ate.matched;
    sum_sq += s.ate.rmse_m * s.ate.rmse_m * static_cast<double>(s.ate.matched);
    length += s.ate.gt_path_length_m;
    list.push_back({{"t_begin", s.t_begin_s},
                    {"t_end", s.t_end_s},
                    {"matched", s.ate.matched},
                    {"rmse", s.ate.rmse_m},
                    {"gt_path_length", s.ate.gt_path_length_m},
                    {"scale", s.ate.alignment.scale},
                    {"estimate", path}});
    if (!args.json) {
      std::printf(
          "stretch %8.2f-%8.2f s: %4zu poses, ATE RMSE %.6f, %.3f %% of %.3f, scale %.6f%s%s\n",
          s.t_begin_s, s.t_end_s, s.ate.matched, s.ate.rmse_m, s.ate.rmse_percent_of_path(),
          s.ate.gt_path_length_m, s.ate.alignment.scale, paths.size() > 1 ? "  " : "",
          paths.size() > 1 ? path.c_str() : "");
    }
  }
  const double rmse = poses ? std::sqrt(sum_sq / static_cast<double>(poses)) : NAN;
  if (args.json) {
    std::cout << nlohmann::json{{"metric", "ate_stretches"},
                                {"split_gaps", args.split_gaps_s},
                                {"stretches", list},
                                {"matched", poses},
                                {"rmse", rmse},
                                {"gt_path_length", length}}
                     .dump()
              << "\n";
  } else {
    std::printf(
        "pooled     %zu stretches with at least %d poses, %zu poses, ATE RMSE %.6f over a "
        "%.3f path (ground-truth gaps > %g s cut it)\n",
        stretches.size(), args.min_poses, poses, rmse, length, args.split_gaps_s);
  }
  if (stretches.empty()) {
    std::fprintf(stderr, "egoexo-eval: no stretch between ground-truth gaps > %g s has %d poses\n",
                 args.split_gaps_s, args.min_poses);
    return 3;
  }
  return 0;
}

int Run(const Args& args) {
  const auto gt = egoexo::slam::ReadTumTrajectory(args.gt_path);
  if (args.split_gaps_s > 0) return RunStretches(args, gt);
  const auto est = egoexo::slam::ReadTumTrajectory(args.est_path);
  const auto name_files = [&](const egoexo::InputError& e) {
    return egoexo::InputError(args.est_path + " vs " + args.gt_path + ": " + e.what());
  };
  nlohmann::json out;
  if (args.command == "ate") {
    egoexo::slam::AteResult ate;
    try {
      ate = egoexo::slam::ComputeAte(gt, est, args.max_dt_s, !args.se3);
    } catch (const egoexo::InputError& e) {
      throw name_files(e);
    }
    const auto& a = ate.alignment;
    if (args.json) {
      out = {{"metric", "ate"},
             {"alignment", args.se3 ? "se3" : "sim3"},
             {"matched", ate.matched},
             {"estimated", ate.estimated},
             {"ground_truth", ate.ground_truth},
             {"rmse", ate.rmse_m},
             {"rmse_percent_of_path", ate.rmse_percent_of_path()},
             {"mean", ate.mean_m},
             {"median", ate.median_m},
             {"max", ate.max_m},
             {"gt_path_length", ate.gt_path_length_m},
             {"scale", a.scale},
             {"rotation",
              {{a.R(0, 0), a.R(0, 1), a.R(0, 2)},
               {a.R(1, 0), a.R(1, 1), a.R(1, 2)},
               {a.R(2, 0), a.R(2, 1), a.R(2, 2)}}},
             {"translation", {a.t.x(), a.t.y(), a.t.z()}}};
      std::cout << out.dump() << "\n";
      return 0;
    }
    std::printf("matched    %zu of %zu estimated poses (%zu ground truth, max dt %g s)\n",
                ate.matched, ate.estimated, ate.ground_truth, args.max_dt_s);
    std::printf("ATE RMSE   %.6f (ground-truth units), %.3f %% of the %.3f path\n", ate.rmse_m,
                ate.rmse_percent_of_path(), ate.gt_path_length_m);
    std::printf("mean       %.6f\nmedian     %.6f\nmax        %.6f\n", ate.mean_m, ate.median_m,
                ate.max_m);
    std::printf("scale      %.6f (%s alignment, ground truth = scale R est + t)\n", a.scale,
                args.se3 ? "SE(3)" : "Sim(3)");
    return 0;
  }
  egoexo::slam::RpeResult rpe;
  try {
    rpe = egoexo::slam::ComputeRpe(gt, est, args.max_dt_s, args.delta);
  } catch (const egoexo::InputError& e) {
    throw name_files(e);
  }
  if (args.json) {
    out = {{"metric", "rpe"},
           {"delta_frames", args.delta},
           {"pairs", rpe.pairs},
           {"trans_rmse", rpe.trans_rmse_m},
           {"rot_rmse_deg", rpe.rot_rmse_deg},  // NaN (no gt rotations) is written as null
           {"scale", rpe.scale}};
    std::cout << out.dump() << "\n";
    return 0;
  }
  std::printf("pairs      %zu (delta %d matched frames, max dt %g s)\n", rpe.pairs, args.delta,
              args.max_dt_s);
  std::printf("RPE trans  %.6f RMSE (ground-truth units, estimate scaled by %.6f)\n",
              rpe.trans_rmse_m, rpe.scale);
  if (std::isnan(rpe.rot_rmse_deg)) {
    std::printf("RPE rot    n/a (the ground truth has no orientations)\n");
  } else {
    std::printf("RPE rot    %.4f deg RMSE\n", rpe.rot_rmse_deg);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  try {
    ParseArgs(argc, argv, &args);
  } catch (const egoexo::InputError& e) {
    std::fprintf(stderr, "egoexo-eval: %s\n%s", e.what(), kUsage);
    return 2;
  }
  try {
    return Run(args);
  } catch (const egoexo::InputError& e) {
    std::fprintf(stderr, "egoexo-eval: %s\n", e.what());
    return 1;
  }
}
