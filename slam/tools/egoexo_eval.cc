// egoexo-eval: trajectory error of an estimate against ground truth (TUM files).
//   egoexo-eval ate GT EST [--max-dt S] [--se3] [--json]
//   egoexo-eval rpe GT EST [--delta N] [--max-dt S] [--json]
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "egoexo/common/error.h"
#include "egoexo/slam/evaluation.h"
#include "egoexo/slam/trajectory.h"

namespace {

constexpr const char* kUsage =
    "usage: egoexo-eval ate GT EST [--max-dt S] [--se3] [--json]\n"
    "       egoexo-eval rpe GT EST [--delta N] [--max-dt S] [--json]\n"
    "GT, EST: TUM trajectories 'timestamp tx ty tz qx qy qz qw' (T_world_cam).\n"
    "  --max-dt S  largest timestamp difference of an associated pair, seconds (0.02)\n"
    "  --se3       rigid alignment, no scale (ATE; default: Sim(3))\n"
    "  --delta N   RPE over poses N matched frames apart (1)\n"
    "  --json      one JSON object on stdout\n";

struct Args {
  std::string command, gt_path, est_path;
  double max_dt_s = 0.02;
  bool se3 = false;
  bool json = false;
  int delta = 1;
};

// False on anything unexpected, so that main prints the usage.
bool ParseArgs(int argc, char** argv, Args* args) {
  if (argc < 4) return false;
  args->command = argv[1];
  if (args->command != "ate" && args->command != "rpe") return false;
  args->gt_path = argv[2];
  args->est_path = argv[3];
  for (int i = 4; i < argc; ++i) {
    const std::string flag = argv[i];
    const bool has_value = i + 1 < argc;
    size_t used = 0;
    try {
      if (flag == "--max-dt" && has_value) {
        const std::string value = argv[++i];
        args->max_dt_s = std::stod(value, &used);
        if (used != value.size() || !std::isfinite(args->max_dt_s) || args->max_dt_s < 0) {
          return false;
        }
      } else if (flag == "--delta" && has_value && args->command == "rpe") {
        const std::string value = argv[++i];
        args->delta = std::stoi(value, &used);
        if (used != value.size() || args->delta < 1) return false;
      } else if (flag == "--se3" && args->command == "ate") {
        args->se3 = true;
      } else if (flag == "--json") {
        args->json = true;
      } else {
        return false;
      }
    } catch (const std::exception&) {
      return false;  // std::stod / std::stoi: not a number, or out of range
    }
  }
  return true;
}

int Run(const Args& args) {
  const auto gt = egoexo::slam::ReadTumTrajectory(args.gt_path);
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
  if (!ParseArgs(argc, argv, &args)) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  try {
    return Run(args);
  } catch (const egoexo::InputError& e) {
    std::fprintf(stderr, "egoexo-eval: %s\n", e.what());
    return 1;
  }
}
