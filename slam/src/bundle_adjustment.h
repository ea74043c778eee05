// Bundle adjustment with Ceres (Huber loss on whitened reprojection errors), over a local window
// of keyframes with the keyframes around it fixed (ORB-SLAM's local BA), or over a whole small
// map (the two-view initialisation).
//
// Threading: the mapping thread (or tracking during initialisation, before mapping sees the
// map). Map data is read without the lock (only this thread writes it) and written back under it.
#pragma once

#include <atomic>

#include "map_types.h"

namespace egoexo::slam::internal {

struct BundleAdjustmentOptions {
  int iterations = 10;
  double huber_delta = 2.447;   // sqrt(5.991): 95 % of a 2-DoF chi² at 1 sigma
  double outlier_chi2 = 5.991;  // observations above this are removed afterwards
};

struct BundleAdjustmentReport {
  int keyframes = 0, fixed_keyframes = 0, points = 0, residuals = 0;
  int removed_observations = 0;
  double initial_rms_px = 0, final_rms_px = 0;
  bool aborted = false;
};

// Optimises `local` keyframes (their points, and the keyframes that also see those points
// fixed); the map's first keyframe is always fixed. `abort` (may be null) stops it early.
BundleAdjustmentReport BundleAdjust(const PinholeIntrinsics& K, const ScalePyramid& pyramid,
                                    Map* map, const std::vector<KeyFrame*>& local,
                                    const BundleAdjustmentOptions& options,
                                    const std::atomic<bool>* abort);

}  // namespace egoexo::slam::internal
