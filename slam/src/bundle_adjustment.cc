#include "bundle_adjustment.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <unordered_map>

#include "reprojection_cost.h"

namespace egoexo::slam::internal {
namespace {

class AbortCallback : public ceres::IterationCallback {
 public:
  explicit AbortCallback(const std::atomic<bool>* abort) : abort_(abort) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return abort_ && abort_->load() ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
  }

 private:
  const std::atomic<bool>* abort_;
};

using Pose6 = std::array<double, 6>;  // angle-axis of R_cw, then t_cw

Pose6 ToPose6(const Isometry3& T) {
  Pose6 x;
  const Eigen::Matrix3d R = T.linear();
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R.data()), x.data());
  x[3] = T.translation().x(), x[4] = T.translation().y(), x[5] = T.translation().z();
  return x;
}

Isometry3 FromPose6(const Pose6& x) {
  Eigen::Matrix3d R;
  ceres::AngleAxisToRotationMatrix(x.data(), ceres::ColumnMajorAdapter3x3(R.data()));
  Isometry3 T = Isometry3::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(x[3], x[4], x[5]);
  return T;
}

}  // namespace

BundleAdjustmentReport BundleAdjust(const PinholeIntrinsics& K, const ScalePyramid& pyramid,
                                    Map* map, const std::vector<KeyFrame*>& local,
                                    const BundleAdjustmentOptions& options,
                                    const std::atomic<bool>* abort) {
  BundleAdjustmentReport report;
  // The problem is read from the map under its lock (tracking adds keyframes, observations and
  // covisibility meanwhile); building and solving it run without it; the result is written back
  // under it.
  std::unique_lock<std::mutex> read_lock(map->mutex);
  std::unordered_map<KeyFrame*, int> kf_index;
  std::vector<KeyFrame*> kfs;
  std::vector<bool> kf_fixed;
  for (KeyFrame* kf : local) {
    if (kf->bad || kf_index.count(kf)) continue;
    kf_index[kf] = static_cast<int>(kfs.size());
    kfs.push_back(kf);
    kf_fixed.push_back(kf->fixed);
  }
  std::unordered_map<MapPoint*, int> point_index;
  std::vector<MapPointPtr> points;
  for (KeyFrame* kf : kfs) {
    for (const MapPointPtr& p : kf->points) {
      if (p && !p->bad && !point_index.count(p.get())) {
        point_index[p.get()] = static_cast<int>(points.size());
        points.push_back(p);
      }
    }
  }
  // Keyframes outside the window that see these points: fixed (ORB-SLAM).
  for (const MapPointPtr& p : points) {
    for (const auto& [kf, index] : p->observations) {
      (void)index;
      if (kf->bad || kf_index.count(kf)) continue;
      kf_index[kf] = static_cast<int>(kfs.size());
      kfs.push_back(kf);
      kf_fixed.push_back(true);
    }
  }
  if (points.empty()) return report;
  // Monocular gauge: one fixed camera leaves the window free to scale about it, and local BA
  // then drifts in scale without bound. Keep at least two fixed (the oldest local ones when the
  // window holds nearly the whole map, early on or after heavy keyframe culling).
  {
    int fixed = static_cast<int>(std::count(kf_fixed.begin(), kf_fixed.end(), true));
    std::vector<size_t> order(kfs.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return kfs[a]->id < kfs[b]->id; });
    const int free_total = static_cast<int>(kfs.size()) - fixed;
    int can_fix = free_total - 1;
    for (size_t i : order) {
      if (fixed >= 2 || can_fix <= 0) break;
      if (kf_fixed[i]) continue;
      kf_fixed[i] = true;
      ++fixed;
      --can_fix;
    }
  }
  std::vector<Pose6> poses(kfs.size());
  for (size_t i = 0; i < kfs.size(); ++i) poses[i] = ToPose6(kfs[i]->T_cam_world);
  std::vector<std::array<double, 3>> xyz(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    xyz[i] = {points[i]->p_world.x(), points[i]->p_world.y(), points[i]->p_world.z()};
  }
  struct Obs {
    int kf, point, keypoint;
  };
  std::vector<Obs> obs;
  for (size_t pi = 0; pi < points.size(); ++pi) {
    for (const auto& [kf, index] : points[pi]->observations) {
      auto it = kf_index.find(kf);
      if (it == kf_index.end()) continue;
      // Ceres fails outright if the first evaluation is invalid: leave points behind a camera out.
      if ((kf->T_cam_world * points[pi]->p_world).z() <= 1e-9) continue;
      obs.push_back({it->second, static_cast<int>(pi), index});
    }
  }
  // What follows reads only copies and the keyframes' immutable features.
  read_lock.unlock();

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss huber(options.huber_delta);
  for (const Obs& o : obs) {
    const Features& f = *kfs[o.kf]->features;
    const double inv_sigma = std::sqrt(pyramid.inv_sigma2[f.keypoints[o.keypoint].octave]);
    problem.AddResidualBlock(ReprojectionCost::Create(f.un[o.keypoint], K, inv_sigma), &huber,
                             poses[o.kf].data(), xyz[o.point].data());
  }
  int free_kfs = 0;
  for (size_t i = 0; i < kfs.size(); ++i) {
    if (!problem.HasParameterBlock(poses[i].data())) continue;
    if (kf_fixed[i]) {
      problem.SetParameterBlockConstant(poses[i].data());
      ++report.fixed_keyframes;
    } else {
      ++free_kfs;
    }
  }
  report.keyframes = free_kfs;
  report.points = static_cast<int>(points.size());
  report.residuals = static_cast<int>(obs.size());
  if (free_kfs == 0 && report.fixed_keyframes == 0) return report;

  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.max_num_iterations = options.iterations;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  AbortCallback callback(abort);
  solver.callbacks.push_back(&callback);
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  report.aborted = abort && abort->load();
  report.initial_rms_px = std::sqrt(2 * summary.initial_cost / std::max<size_t>(1, obs.size()));
  report.final_rms_px = std::sqrt(2 * summary.final_cost / std::max<size_t>(1, obs.size()));

  // Write back under the lock; remove observations that stayed outliers.
  std::lock_guard<std::mutex> lock(map->mutex);
  for (size_t i = 0; i < kfs.size(); ++i) {
    if (!kf_fixed[i] && !kfs[i]->bad) {
      const Isometry3 T = FromPose6(poses[i]);
      if (DebugLog()) {
        std::fprintf(
            stderr, "  [ba] kf %lu moved %.4f units, %.3f deg\n", (unsigned long)kfs[i]->id,
            (T.inverse().translation() - kfs[i]->Centre()).norm(),
            Eigen::AngleAxisd(T.linear() * kfs[i]->T_cam_world.linear().transpose()).angle() *
                57.3);
      }
      kfs[i]->T_cam_world = T;
    }
  }
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i]->bad) points[i]->p_world = Eigen::Vector3d(xyz[i][0], xyz[i][1], xyz[i][2]);
  }
  for (const Obs& o : obs) {
    KeyFrame* kf = kfs[o.kf];
    const MapPointPtr& p = points[o.point];
    if (kf->bad || p->bad) continue;
    auto it = p->observations.find(kf);
    if (it == p->observations.end() || it->second != o.keypoint) continue;
    const Eigen::Vector3d pc = kf->T_cam_world * p->p_world;
    const cv::KeyPoint& kp = kf->features->keypoints[o.keypoint];
    bool outlier = pc.z() <= 0;
    if (!outlier) {
      const Eigen::Vector2d uv(K.fx * pc.x() / pc.z() + K.cx, K.fy * pc.y() / pc.z() + K.cy);
      outlier = (uv - kf->features->un[o.keypoint]).squaredNorm() * pyramid.inv_sigma2[kp.octave] >
                options.outlier_chi2;
    }
    if (outlier) {
      map->EraseObservation(p, kf);
      ++report.removed_observations;
    }
  }
  for (const MapPointPtr& p : points) map->UpdatePointStatistics(p.get(), pyramid);
  return report;
}

}  // namespace egoexo::slam::internal
