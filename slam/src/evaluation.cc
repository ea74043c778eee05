#include "egoexo/slam/evaluation.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <tuple>

#include "egoexo/common/error.h"

namespace egoexo::slam {
namespace {

constexpr size_t kMinMatches = 3;

std::string FormatSeconds(double t_s) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", t_s);
  return buf;
}

void CheckSorted(const std::vector<StampedPose>& poses, const char* which) {
  for (size_t i = 1; i < poses.size(); ++i) {
    if (poses[i].t_s < poses[i - 1].t_s) {
      throw InputError(std::string(which) + " trajectory is not sorted by time (pose " +
                       std::to_string(i) + ")");
    }
  }
}

std::vector<std::pair<size_t, size_t>> AssociateAtLeast3(const std::vector<StampedPose>& gt,
                                                         const std::vector<StampedPose>& est,
                                                         double max_dt_s) {
  auto pairs = AssociateByTime(gt, est, max_dt_s);
  if (pairs.size() < kMinMatches) {
    throw InputError("only " + std::to_string(pairs.size()) + " of " + std::to_string(est.size()) +
                     " estimated poses match a ground-truth pose (of " + std::to_string(gt.size()) +
                     ") within " + FormatSeconds(max_dt_s) + " s; need at least 3");
  }
  return pairs;
}

double RotationAngleDeg(const Eigen::Matrix3d& R) {
  // atan2 of the axis-angle's sine and cosine parts: accurate near 0 and near 180 degrees.
  const Eigen::Vector3d axis_sin(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  return std::atan2(0.5 * axis_sin.norm(), 0.5 * (R.trace() - 1.0)) * 180.0 / M_PI;
}

}  // namespace

Sim3 AlignUmeyama(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& gt,
                  bool with_scale) {
  if (est.size() != gt.size() || est.size() < kMinMatches) {
    throw InputError(
        "alignment needs the same number (at least 3) of estimated and "
        "ground-truth positions, not " +
        std::to_string(est.size()) + " and " + std::to_string(gt.size()));
  }
  Eigen::Matrix3Xd p_est(3, est.size()), p_gt(3, gt.size());
  for (size_t i = 0; i < est.size(); ++i) {
    p_est.col(static_cast<Eigen::Index>(i)) = est[i];
    p_gt.col(static_cast<Eigen::Index>(i)) = gt[i];
  }
  // Eigen::umeyama divides by the estimate's variance: refuse a degenerate estimate first.
  if (!((p_est.colwise() - p_est.rowwise().mean()).squaredNorm() > 0))
    throw InputError("alignment: the estimated positions all coincide");
  // gt ~ T est, with T = [scale * R | t] (Umeyama 1991, Eigen's implementation: a proper
  // rotation, the weakest axis flipped when the best orthogonal fit is a reflection).
  const Eigen::Matrix4d T = Eigen::umeyama(p_est, p_gt, with_scale);
  Sim3 sim;
  sim.scale = with_scale ? std::cbrt(T.topLeftCorner<3, 3>().determinant()) : 1.0;
  sim.R = T.topLeftCorner<3, 3>() / sim.scale;
  sim.t = T.topRightCorner<3, 1>();
  return sim;
}

std::vector<std::pair<size_t, size_t>> AssociateByTime(const std::vector<StampedPose>& gt,
                                                       const std::vector<StampedPose>& est,
                                                       double max_dt_s) {
  CheckSorted(gt, "ground-truth");
  CheckSorted(est, "estimated");
  // Every (gt, est) pair within max_dt, then greedily the closest first, each pose used once.
  std::vector<std::tuple<double, size_t, size_t>> candidates;  // |dt|, gt index, est index
  for (size_t e = 0; e < est.size(); ++e) {
    const double t = est[e].t_s;
    auto it = std::lower_bound(gt.begin(), gt.end(), t - max_dt_s,
                               [](const StampedPose& p, double v) { return p.t_s < v; });
    for (; it != gt.end() && it->t_s <= t + max_dt_s; ++it) {
      candidates.emplace_back(std::abs(it->t_s - t), static_cast<size_t>(it - gt.begin()), e);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<bool> gt_used(gt.size(), false), est_used(est.size(), false);
  std::vector<std::pair<size_t, size_t>> pairs;
  for (const auto& [dt, g, e] : candidates) {
    if (gt_used[g] || est_used[e]) continue;
    gt_used[g] = est_used[e] = true;
    pairs.emplace_back(g, e);
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const auto& a, const auto& b) { return a.second < b.second; });
  return pairs;
}

double AteResult::rmse_percent_of_path() const {
  if (!(gt_path_length_m > 0)) return std::numeric_limits<double>::quiet_NaN();
  return 100.0 * rmse_m / gt_path_length_m;
}

AteResult ComputeAte(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                     double max_dt_s, bool with_scale) {
  const auto pairs = AssociateAtLeast3(gt, est, max_dt_s);
  std::vector<Eigen::Vector3d> p_est, p_gt;
  for (const auto& [g, e] : pairs) {
    p_gt.push_back(gt[g].T_world_cam.translation());
    p_est.push_back(est[e].T_world_cam.translation());
  }
  AteResult result;
  result.matched = pairs.size();
  result.estimated = est.size();
  result.ground_truth = gt.size();
  result.alignment = AlignUmeyama(p_est, p_gt, with_scale);
  std::vector<double> errors;
  double sum = 0, sum_sq = 0;
  for (size_t i = 0; i < p_est.size(); ++i) {
    const double err = (result.alignment.Apply(p_est[i]) - p_gt[i]).norm();
    errors.push_back(err);
    sum += err;
    sum_sq += err * err;
    result.max_m = std::max(result.max_m, err);
    if (i > 0) result.gt_path_length_m += (p_gt[i] - p_gt[i - 1]).norm();
  }
  const double n = static_cast<double>(errors.size());
  result.rmse_m = std::sqrt(sum_sq / n);
  result.mean_m = sum / n;
  std::sort(errors.begin(), errors.end());
  const size_t mid = errors.size() / 2;
  result.median_m = errors.size() % 2 ? errors[mid] : 0.5 * (errors[mid - 1] + errors[mid]);
  return result;
}

std::vector<StretchAte> ComputeAteByStretch(const std::vector<StampedPose>& gt,
                                            const std::vector<StampedPose>& est, double max_gap_s,
                                            size_t min_poses, double max_dt_s, bool with_scale) {
  // A gap narrower than two association windows would let one estimated pose match the end of
  // one stretch and the start of the next (counted twice when pooled).
  if (!(max_gap_s > 2 * max_dt_s)) {
    throw InputError("the gap that cuts stretches (" + std::to_string(max_gap_s) +
                     " s) must be more than twice the association window (" +
                     std::to_string(max_dt_s) + " s)");
  }
  if (min_poses < 3) throw InputError("a stretch needs at least 3 poses to be aligned");
  std::vector<StretchAte> out;
  size_t begin = 0;
  for (size_t i = 1; i <= gt.size(); ++i) {
    if (i < gt.size() && gt[i].t_s - gt[i - 1].t_s <= max_gap_s) continue;
    const std::vector<StampedPose> stretch(gt.begin() + begin, gt.begin() + i);  // gt[begin, i)
    begin = i;
    if (AssociateByTime(stretch, est, max_dt_s).size() < min_poses) continue;
    try {
      out.push_back({stretch.front().t_s, stretch.back().t_s,
                     ComputeAte(stretch, est, max_dt_s, with_scale)});
    } catch (const InputError& e) {  // e.g. an estimate that does not move over the stretch
      char range[64];
      std::snprintf(range, sizeof(range), "the stretch %.3f-%.3f s: ", stretch.front().t_s,
                    stretch.back().t_s);
      throw InputError(range + std::string(e.what()));
    }
  }
  return out;
}

RpeResult ComputeRpe(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                     double max_dt_s, int delta_frames) {
  if (delta_frames < 1) {
    throw InputError("RPE delta must be at least 1 frame, not " + std::to_string(delta_frames));
  }
  const auto pairs = AssociateAtLeast3(gt, est, max_dt_s);
  const AteResult ate = ComputeAte(gt, est, max_dt_s, /*with_scale=*/true);
  bool gt_has_rotations = false;
  for (const auto& [g, e] : pairs) {
    if (!gt[g].T_world_cam.linear().isIdentity(1e-12)) gt_has_rotations = true;
  }
  const size_t delta = static_cast<size_t>(delta_frames);
  if (delta >= pairs.size()) {
    throw InputError("RPE delta of " + std::to_string(delta) + " frames leaves no pair among " +
                     std::to_string(pairs.size()) + " matched poses");
  }
  RpeResult result;
  result.scale = ate.alignment.scale;
  double trans_sq = 0, rot_sq = 0;
  for (size_t k = 0; k + delta < pairs.size(); ++k) {
    const Isometry3& G0 = gt[pairs[k].first].T_world_cam;
    const Isometry3& G1 = gt[pairs[k + delta].first].T_world_cam;
    Isometry3 E0 = est[pairs[k].second].T_world_cam;
    Isometry3 E1 = est[pairs[k + delta].second].T_world_cam;
    if (gt_has_rotations) {
      // Relative motion in the first camera's frame, the estimate's translation in gt units.
      E0.translation() *= result.scale;
      E1.translation() *= result.scale;
      const Isometry3 rel_gt = G0.inverse() * G1;
      const Isometry3 rel_est = E0.inverse() * E1;
      const Isometry3 err = rel_gt.inverse() * rel_est;
      trans_sq += err.translation().squaredNorm();
      const double angle_deg = RotationAngleDeg(err.linear());
      rot_sq += angle_deg * angle_deg;
    } else {
      // Position-only ground truth: compare world displacements after the ATE alignment.
      const Eigen::Vector3d d_gt = G1.translation() - G0.translation();
      const Eigen::Vector3d d_est =
          result.scale * (ate.alignment.R * (E1.translation() - E0.translation()));
      trans_sq += (d_gt - d_est).squaredNorm();
    }
    ++result.pairs;
  }
  const double n = static_cast<double>(result.pairs);
  result.trans_rmse_m = std::sqrt(trans_sq / n);
  result.rot_rmse_deg =
      gt_has_rotations ? std::sqrt(rot_sq / n) : std::numeric_limits<double>::quiet_NaN();
  return result;
}

}  // namespace egoexo::slam
