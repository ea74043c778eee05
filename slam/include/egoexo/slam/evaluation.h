// Trajectory evaluation against ground truth: absolute trajectory error after a Sim(3) (or
// SE(3)) Umeyama alignment, and relative pose error. Positions are in the ground truth's units
// (metres for KITTI / EuRoC); the estimate may be in any scale (monocular SLAM units). Pure
// functions; any thread may call them.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <utility>
#include <vector>

#include "egoexo/slam/trajectory.h"

namespace egoexo::slam {

// p_gt = scale R p_est + t: maps estimated positions into the ground truth's frame and units.
struct Sim3 {
  double scale = 1;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const { return scale * (R * p) + t; }
};

// Least-squares similarity (with_scale) or rigid transform taking `est` onto `gt` (Umeyama 1991;
// R is a proper rotation even when the best orthogonal fit is a reflection). Both the same size,
// at least 3 points; throws InputError when the estimate's points all coincide.
Sim3 AlignUmeyama(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& gt,
                  bool with_scale);

// Pairs (gt index, est index): each estimated pose matched to the nearest ground-truth pose
// within `max_dt_s`, one-to-one (closest pairs first, as TUM's associate.py), ordered by est
// index. Both trajectories must be sorted by time (InputError otherwise).
std::vector<std::pair<size_t, size_t>> AssociateByTime(const std::vector<StampedPose>& gt,
                                                       const std::vector<StampedPose>& est,
                                                       double max_dt_s);

struct AteResult {
  size_t matched = 0;                                      // associated pose pairs
  size_t estimated = 0;                                    // poses in the estimate
  size_t ground_truth = 0;                                 // poses in the ground truth
  double rmse_m = 0, mean_m = 0, median_m = 0, max_m = 0;  // position errors after alignment
  double gt_path_length_m = 0;  // length of the matched ground-truth path
  Sim3 alignment;               // est -> gt

  // RMSE as a percentage of the matched path length (NaN for a path of zero length).
  double rmse_percent_of_path() const;
};

// ATE on positions. Throws InputError if fewer than 3 poses associate.
AteResult ComputeAte(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                     double max_dt_s = 0.02, bool with_scale = true);

// ATE per stretch of the ground truth: it is cut wherever two consecutive ground-truth
// timestamps are more than `max_gap_s` apart, and each stretch with at least `min_poses` (>= 3)
// associated poses gets its own alignment. For ground truth that cannot be trusted across its
// gaps (SUBVO's is interpolated per frame index, whatever the time between frames), and for an
// estimate in several maps. Stretches in time order; none when no stretch has enough poses.
// Throws InputError unless max_gap_s > 2 max_dt_s and min_poses >= 3, on unsorted input, or
// naming the stretch whose alignment fails.
struct StretchAte {
  double t_begin_s = 0, t_end_s = 0;  // the stretch's first and last ground-truth timestamps
  AteResult ate;
};
std::vector<StretchAte> ComputeAteByStretch(const std::vector<StampedPose>& gt,
                                            const std::vector<StampedPose>& est, double max_gap_s,
                                            size_t min_poses = 10, double max_dt_s = 0.02,
                                            bool with_scale = true);

struct RpeResult {
  size_t pairs = 0;         // relative motions compared
  double trans_rmse_m = 0;  // translation error of the relative motion, gt units
  double rot_rmse_deg = 0;  // rotation error of the relative motion; NaN without gt rotations
  double scale = 1;         // the ATE Sim(3) scale applied to the estimate's translations
};

// RPE between associated poses `delta_frames` apart (in matched poses), the estimate scaled by
// the ATE Sim(3) scale first. The relative motion T_k^-1 T_k+delta is compared in the camera
// frame; when the ground truth's orientations are placeholders (identity for every pose, e.g.
// position-only ground truth) the displacements are compared in the world frame after the ATE
// alignment instead, and rot_rmse_deg is NaN. Throws InputError if fewer than 3 poses associate
// or delta_frames < 1 leaves no pair.
RpeResult ComputeRpe(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                     double max_dt_s = 0.02, int delta_frames = 1);

}  // namespace egoexo::slam
