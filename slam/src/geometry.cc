#include "geometry.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "map_types.h"
#include "reprojection_cost.h"

namespace egoexo::slam::internal {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Matrix3d KMatrix(const PinholeIntrinsics& K) {
  Eigen::Matrix3d k;
  k << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1;
  return k;
}

}  // namespace

std::optional<Eigen::Vector3d> Triangulate(const PinholeIntrinsics& K, const Isometry3& T1,
                                           const Isometry3& T2, const Eigen::Vector2d& uv1,
                                           const Eigen::Vector2d& uv2) {
  // Rows of x × (P X) = 0 in normalised coordinates (better conditioned than pixels).
  const Eigen::Vector2d x1((uv1.x() - K.cx) / K.fx, (uv1.y() - K.cy) / K.fy);
  const Eigen::Vector2d x2((uv2.x() - K.cx) / K.fx, (uv2.y() - K.cy) / K.fy);
  const Eigen::Matrix<double, 3, 4> P1 = T1.matrix().topRows<3>();
  const Eigen::Matrix<double, 3, 4> P2 = T2.matrix().topRows<3>();
  Eigen::Matrix4d A;
  A.row(0) = x1.x() * P1.row(2) - P1.row(0);
  A.row(1) = x1.y() * P1.row(2) - P1.row(1);
  A.row(2) = x2.x() * P2.row(2) - P2.row(0);
  A.row(3) = x2.y() * P2.row(2) - P2.row(1);
  Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d X = svd.matrixV().col(3);
  if (std::abs(X.w()) < 1e-12) return std::nullopt;
  const Eigen::Vector3d p = X.head<3>() / X.w();
  if (!p.allFinite()) return std::nullopt;
  return p;
}

Isometry3 ExpSE3(const Eigen::Matrix<double, 6, 1>& xi) {
  const Eigen::Vector3d rho = xi.head<3>(), phi = xi.tail<3>();
  const double theta = phi.norm();
  Eigen::Matrix3d R, V;
  const Eigen::Matrix3d W = Skew(phi);
  if (theta < 1e-10) {
    R = Eigen::Matrix3d::Identity() + W;
    V = Eigen::Matrix3d::Identity() + 0.5 * W;
  } else {
    R = Eigen::AngleAxisd(theta, phi / theta).toRotationMatrix();
    const double a = (1 - std::cos(theta)) / (theta * theta);
    const double b = (theta - std::sin(theta)) / (theta * theta * theta);
    V = Eigen::Matrix3d::Identity() + a * W + b * W * W;
  }
  Isometry3 T = Isometry3::Identity();
  T.linear() = R;
  T.translation() = V * rho;
  return T;
}

Eigen::Matrix<double, 6, 1> LogSE3(const Isometry3& T) {
  const Eigen::AngleAxisd aa(T.linear());
  const double theta = aa.angle();
  const Eigen::Vector3d phi = theta * aa.axis();
  const Eigen::Matrix3d W = Skew(phi);
  // V^-1 of ExpSE3's V = I + a W + b W^2 (Barfoot, State Estimation for Robotics, 7.1.9).
  Eigen::Matrix3d V_inv;
  if (theta < 1e-6) {
    V_inv = Eigen::Matrix3d::Identity() - 0.5 * W + W * W / 12.0;
  } else {
    const double c = (1 - theta * std::sin(theta) / (2 * (1 - std::cos(theta)))) / (theta * theta);
    V_inv = Eigen::Matrix3d::Identity() - 0.5 * W + c * W * W;
  }
  Eigen::Matrix<double, 6, 1> xi;
  xi.head<3>() = V_inv * T.translation();
  xi.tail<3>() = phi;
  return xi;
}

Isometry3 IsometryFromCv(const cv::Mat& rotation, const cv::Mat& translation) {
  cv::Mat R = rotation;
  if (rotation.total() == 3) cv::Rodrigues(rotation, R);
  Eigen::Matrix3d R_e;
  Eigen::Vector3d t_e;
  cv::cv2eigen(R, R_e);
  cv::cv2eigen(translation, t_e);
  Isometry3 T = Isometry3::Identity();
  T.linear() = R_e;
  T.translation() = t_e;
  return T;
}

cv::Matx33d CameraMatrix(const PinholeIntrinsics& K) {
  return cv::Matx33d(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
}

Isometry3 ScaleMotion(const Isometry3& T, double ratio) { return ExpSE3(ratio * LogSE3(T)); }

bool PoseResidual(const PinholeIntrinsics& K, const Isometry3& T, const Eigen::Vector3d& p_world,
                  const Eigen::Vector2d& uv, Eigen::Vector2d* r, Eigen::Matrix<double, 2, 6>* J) {
  const Eigen::Vector3d p = T * p_world;
  if (p.z() <= 1e-6) return false;
  const double iz = 1.0 / p.z();
  *r = Eigen::Vector2d(K.fx * p.x() * iz + K.cx, K.fy * p.y() * iz + K.cy) - uv;
  if (J) {
    Eigen::Matrix<double, 2, 3> Jp;
    Jp << K.fx * iz, 0, -K.fx * p.x() * iz * iz, 0, K.fy * iz, -K.fy * p.y() * iz * iz;
    Eigen::Matrix<double, 3, 6> Jxi;
    Jxi.leftCols<3>() = Eigen::Matrix3d::Identity();
    Jxi.rightCols<3>() = -Skew(p);
    *J = Jp * Jxi;
  }
  return true;
}

int OptimizePose(const PinholeIntrinsics& K, const std::vector<PoseObservation>& obs,
                 const PoseOptimizationOptions& options, Isometry3* T_cam_world,
                 std::vector<bool>* outlier) {
  outlier->assign(obs.size(), false);
  if (obs.size() < 3) return 0;
  Isometry3 T = *T_cam_world;
  int inliers = 0;
  for (int round = 0; round < options.rounds; ++round) {
    for (int it = 0; it < options.iterations_per_round; ++it) {
      Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
      int used = 0;
      for (size_t i = 0; i < obs.size(); ++i) {
        if ((*outlier)[i]) continue;
        Eigen::Vector2d r;
        Eigen::Matrix<double, 2, 6> J;
        if (!PoseResidual(K, T, obs[i].p_world, obs[i].uv, &r, &J)) continue;
        // Huber weight on the whitened residual.
        const double e = std::sqrt(r.squaredNorm() * obs[i].inv_sigma2);
        const double w =
            (e <= options.huber_delta ? 1.0 : options.huber_delta / e) * obs[i].inv_sigma2;
        H.noalias() += w * J.transpose() * J;
        b.noalias() -= w * J.transpose() * r;
        ++used;
      }
      if (used < 3) break;
      const Eigen::Matrix<double, 6, 1> dx = H.ldlt().solve(b);
      if (!dx.allFinite()) break;
      T = ExpSE3(dx) * T;
      if (dx.squaredNorm() < 1e-12) break;
    }
    // Re-classify every observation (an outlier may come back once the pose is better).
    inliers = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      Eigen::Vector2d r;
      const bool front = PoseResidual(K, T, obs[i].p_world, obs[i].uv, &r, nullptr);
      const double chi2 = front ? r.squaredNorm() * obs[i].inv_sigma2 : 1e9;
      (*outlier)[i] = chi2 > options.chi2_threshold;
      if (!(*outlier)[i]) ++inliers;
    }
    if (inliers < 10) break;
  }
  *T_cam_world = T;
  return inliers;
}

namespace {

struct Candidate {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

// The nearest rotation (decompositions of H and E are rotations only up to rounding).
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) R = -R;
  return R;
}

// Triangulates the inlier matches with camera 2 at [R | t]; counts points in front of both
// cameras, reprojecting within 2 sigma, and their parallax (ORB-SLAM's CheckRT).
int CheckRT(const PinholeIntrinsics& K, const Candidate& c, const std::vector<Eigen::Vector2d>& uv1,
            const std::vector<Eigen::Vector2d>& uv2, const std::vector<bool>& inlier,
            double sigma_px, std::vector<Eigen::Vector3d>* points, std::vector<bool>* good,
            double* median_parallax_deg) {
  Isometry3 T1 = Isometry3::Identity(), T2 = Isometry3::Identity();
  T2.linear() = c.R;
  T2.translation() = c.t;
  const Eigen::Vector3d O2 = -c.R.transpose() * c.t;
  const double th2 = 4.0 * sigma_px * sigma_px;
  points->assign(uv1.size(), Eigen::Vector3d::Zero());
  good->assign(uv1.size(), false);
  std::vector<double> parallax_deg;
  int n_good = 0;
  for (size_t i = 0; i < uv1.size(); ++i) {
    if (!inlier[i]) continue;
    const auto p = Triangulate(K, T1, T2, uv1[i], uv2[i]);
    if (!p) continue;
    const Eigen::Vector3d n1 = p->normalized(), n2 = (*p - O2).normalized();
    const double cos_parallax = n1.dot(n2);
    const Eigen::Vector3d p2 = c.R * *p + c.t;
    if (p->z() <= 0 || p2.z() <= 0) continue;
    const Eigen::Vector2d e1 =
        Eigen::Vector2d(K.fx * p->x() / p->z() + K.cx, K.fy * p->y() / p->z() + K.cy) - uv1[i];
    const Eigen::Vector2d e2 =
        Eigen::Vector2d(K.fx * p2.x() / p2.z() + K.cx, K.fy * p2.y() / p2.z() + K.cy) - uv2[i];
    if (e1.squaredNorm() > th2 || e2.squaredNorm() > th2) continue;
    parallax_deg.push_back(std::acos(std::clamp(cos_parallax, -1.0, 1.0)) * 180.0 / M_PI);
    ++n_good;
    (*points)[i] = *p;
    // Points with almost no parallax are good for the count but too uncertain to map.
    (*good)[i] = cos_parallax < 0.99998;
  }
  if (!parallax_deg.empty()) {
    std::nth_element(parallax_deg.begin(), parallax_deg.begin() + parallax_deg.size() / 2,
                     parallax_deg.end());
    *median_parallax_deg = parallax_deg[parallax_deg.size() / 2];
  } else {
    *median_parallax_deg = 0;
  }
  return n_good;
}

// Median image distance (pixels) that remains after the best pure rotation maps the first
// view's rays onto the second's (Kabsch on unit bearings). A camera that only rotated (or stood
// still) leaves noise; translation leaves parallax. This is the test that no candidate's own
// parallax can fake: a static camera's noise admits a "motion" with a degree of parallax.
double RotationOnlyResidualPx(const PinholeIntrinsics& K, const std::vector<Eigen::Vector2d>& uv1,
                              const std::vector<Eigen::Vector2d>& uv2) {
  if (uv1.size() < 3) return 0;
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  std::vector<Eigen::Vector3d> b1(uv1.size()), b2(uv1.size());
  for (size_t i = 0; i < uv1.size(); ++i) {
    b1[i] = K.Unproject(uv1[i]).normalized();
    b2[i] = K.Unproject(uv2[i]).normalized();
    M += b2[i] * b1[i].transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
  std::vector<double> d;
  for (size_t i = 0; i < uv1.size(); ++i) {
    const Eigen::Vector3d r = R * b1[i];
    if (r.z() <= 1e-6) continue;
    d.push_back((K.Project(r) - uv2[i]).norm());
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

// Two-view bundle adjustment of one candidate motion (camera 1 fixed at the origin, |t| = 1
// after): every candidate is compared at its best fit, not at the rough decomposition of a
// noisy H or E, whose error alone can fail the reprojection test on the true motion.
void RefineCandidate(const PinholeIntrinsics& K, const std::vector<Eigen::Vector2d>& uv1,
                     const std::vector<Eigen::Vector2d>& uv2, double sigma_px, Candidate* c) {
  Isometry3 T2 = Isometry3::Identity();
  T2.linear() = c->R;
  T2.translation() = c->t;
  const Eigen::Vector3d O2 = -c->R.transpose() * c->t;
  double pose[6];
  const Eigen::Matrix3d R0 = c->R;
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R0.data()), pose);
  pose[3] = c->t.x(), pose[4] = c->t.y(), pose[5] = c->t.z();
  std::vector<std::array<double, 3>> points;
  std::vector<size_t> index;
  for (size_t i = 0; i < uv1.size(); ++i) {
    const auto p = Triangulate(K, Isometry3::Identity(), T2, uv1[i], uv2[i]);
    if (!p || p->z() <= 1e-6 || (T2 * *p).z() <= 1e-6) continue;
    if ((p->normalized()).dot((*p - O2).normalized()) > 0.99998) continue;
    points.push_back({p->x(), p->y(), p->z()});
    index.push_back(i);
  }
  if (points.size() < 10) return;
  ceres::Problem problem;
  ceres::LossFunction* loss = new ceres::HuberLoss(std::sqrt(5.991));
  const double w = 1.0 / sigma_px;
  double zero_pose[6] = {0, 0, 0, 0, 0, 0};
  for (size_t k = 0; k < points.size(); ++k) {
    problem.AddResidualBlock(ReprojectionCost::Create(uv1[index[k]], K, w), loss, zero_pose,
                             points[k].data());
    problem.AddResidualBlock(ReprojectionCost::Create(uv2[index[k]], K, w), loss, pose,
                             points[k].data());
  }
  problem.SetParameterBlockConstant(zero_pose);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.max_num_iterations = 15;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  ceres::AngleAxisToRotationMatrix(pose, ceres::ColumnMajorAdapter3x3(c->R.data()));
  c->t = Eigen::Vector3d(pose[3], pose[4], pose[5]).normalized();
}

}  // namespace

std::optional<TwoViewResult> ReconstructTwoView(const PinholeIntrinsics& K,
                                                const std::vector<Eigen::Vector2d>& uv1,
                                                const std::vector<Eigen::Vector2d>& uv2,
                                                const TwoViewOptions& o, const char** why_not) {
  auto fail = [&](const char* why) -> std::optional<TwoViewResult> {
    if (why_not) *why_not = why;
    return std::nullopt;
  };
  const size_t n = uv1.size();
  if (n < 20) return fail("too few matches");
  std::vector<cv::Point2f> a(n), b(n);
  for (size_t i = 0; i < n; ++i) {
    a[i] = cv::Point2f(static_cast<float>(uv1[i].x()), static_cast<float>(uv1[i].y()));
    b[i] = cv::Point2f(static_cast<float>(uv2[i].x()), static_cast<float>(uv2[i].y()));
  }
  const double th_h = std::sqrt(5.991) * o.sigma_px, th_f = std::sqrt(3.841) * o.sigma_px;
  cv::Mat cv_h =
      cv::findHomography(a, b, cv::RANSAC, th_h, cv::noArray(), o.ransac_iterations * 10, 0.999);
  // The calibrated five-point essential matrix is far more accurate than an uncalibrated
  // seven/eight-point F; F = K^-T E K^-1 is what the model selection scores.
  const Eigen::Matrix3d Km = KMatrix(K);
  const cv::Mat cv_k(CameraMatrix(K));
  cv::Mat cv_e = cv::findEssentialMat(a, b, cv_k, cv::RANSAC, 0.999, th_f);
  if (cv_h.empty() && cv_e.empty()) return fail("no model");
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero(), F = Eigen::Matrix3d::Zero(),
                  E = Eigen::Matrix3d::Zero();
  if (!cv_h.empty()) cv::cv2eigen(cv_h, H);
  if (cv_e.rows >= 3 && cv_e.cols == 3) {  // (several stacked solutions: take the first)
    cv::cv2eigen(cv_e.rowRange(0, 3), E);
    const Eigen::Matrix3d Kinv = Km.inverse();
    F = Kinv.transpose() * E * Kinv;
  }

  // ORB-SLAM's scores: sum of max(0, 5.99 - d²/σ²) over both transfer errors.
  const double inv_s2 = 1.0 / (o.sigma_px * o.sigma_px);
  // A transfer error d (in sigma^2 units) is an inlier under the model's chi2 `gate` and then
  // scores 5.991 - d (one scale for both models, as ORB-SLAM).
  const auto Gate = [](double d, double gate, double* score) {
    if (d > gate) return false;
    *score += 5.991 - d;
    return true;
  };
  double s_h = 0, s_f = 0;
  std::vector<bool> in_h(n, false), in_f(n, false);
  const Eigen::Matrix3d Hinv =
      H.determinant() != 0 ? Eigen::Matrix3d(H.inverse()) : Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x1 = uv1[i].homogeneous(), x2 = uv2[i].homogeneous();
    if (!H.isZero()) {
      const Eigen::Vector3d h12 = H * x1, h21 = Hinv * x2;
      const double d1 = (h12.hnormalized() - uv2[i]).squaredNorm() * inv_s2;
      const double d2 = (h21.hnormalized() - uv1[i]).squaredNorm() * inv_s2;
      const bool in1 = Gate(d1, 5.991, &s_h), in2 = Gate(d2, 5.991, &s_h);
      in_h[i] = in1 && in2;
    }
    if (!F.isZero()) {
      const Eigen::Vector3d l2 = F * x1, l1 = F.transpose() * x2;
      const double num2 = x2.dot(l2), num1 = x1.dot(l1);
      const double d2 = num2 * num2 / (l2.head<2>().squaredNorm() + 1e-18) * inv_s2;
      const double d1 = num1 * num1 / (l1.head<2>().squaredNorm() + 1e-18) * inv_s2;
      const bool in2 = Gate(d2, 3.841, &s_f), in1 = Gate(d1, 3.841, &s_f);
      in_f[i] = in1 && in2;
    }
  }
  TwoViewResult result;
  result.score_ratio_h = s_h / std::max(1e-9, s_h + s_f);
  result.used_homography = result.score_ratio_h > o.h_ratio_threshold;
  // The score ratio picks the model whose inliers the map must explain (ORB-SLAM). The motion
  // itself is chosen among the candidates of both models, each triangulating every match: a
  // homography has two mirror solutions that its own (planar) inliers cannot tell apart, but the
  // points off the plane (rocks, relief) can.
  const std::vector<bool>& model_inlier = result.used_homography ? in_h : in_f;
  const int n_inliers =
      static_cast<int>(std::count(model_inlier.begin(), model_inlier.end(), true));
  if (n_inliers < o.min_triangulated) return fail("too few model inliers");
  // Every match, not only the inliers of a (possibly mirrored) model: the off-plane points are
  // outliers of the wrong solution's model, and they are the evidence against it.
  const std::vector<bool> inlier(n, true);

  std::vector<Candidate> candidates;
  if (!H.isZero()) {
    std::vector<cv::Mat> Rs, ts, normals;
    cv::decomposeHomographyMat(cv_h, cv_k, Rs, ts, normals);
    for (size_t i = 0; i < Rs.size(); ++i) {
      Candidate c;
      cv::cv2eigen(Rs[i], c.R);
      cv::cv2eigen(ts[i], c.t);
      candidates.push_back(c);
    }
  }
  if (!E.isZero()) {
    cv::Mat cv_e3, R1, R2, t;
    cv::eigen2cv(E, cv_e3);
    cv::decomposeEssentialMat(cv_e3, R1, R2, t);
    Eigen::Matrix3d r1, r2;
    Eigen::Vector3d tt;
    cv::cv2eigen(R1, r1);
    cv::cv2eigen(R2, r2);
    cv::cv2eigen(t, tt);
    for (const Candidate& c :
         {Candidate{r1, tt}, Candidate{r1, -tt}, Candidate{r2, tt}, Candidate{r2, -tt}}) {
      candidates.push_back(c);
    }
  }
  struct Scored {
    int good = 0;
    double parallax = 0;
    std::vector<Eigen::Vector3d> points;
    std::vector<bool> flags;
  };
  std::vector<Scored> scored(candidates.size());
  int best = -1;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i].t.norm() < 1e-12) continue;
    candidates[i].t.normalize();
    candidates[i].R = NearestRotation(candidates[i].R);
    Scored& sc = scored[i];
    sc.good = CheckRT(K, candidates[i], uv1, uv2, inlier, o.sigma_px, &sc.points, &sc.flags,
                      &sc.parallax);
  }
  int max_good = 0;
  for (const Scored& sc : scored) max_good = std::max(max_good, sc.good);
  for (size_t i = 0; i < candidates.size(); ++i) {
    Scored& sc = scored[i];
    // Only plausible candidates are worth a refinement (a few ms each).
    if (sc.good < 0.5 * max_good || sc.good < 10) continue;
    RefineCandidate(K, uv1, uv2, o.sigma_px, &candidates[i]);
    sc.good = CheckRT(K, candidates[i], uv1, uv2, inlier, o.sigma_px, &sc.points, &sc.flags,
                      &sc.parallax);
    if (DebugLog()) {
      std::fprintf(stderr,
                   "[init] candidate %zu (%s): good %d, parallax %.2f deg, rot %.2f deg, t (%.2f "
                   "%.2f %.2f)\n",
                   i, i < candidates.size() - (E.isZero() ? 0 : 4) ? "H" : "E", sc.good,
                   sc.parallax, Eigen::AngleAxisd(candidates[i].R).angle() * 180 / M_PI,
                   candidates[i].t.x(), candidates[i].t.y(), candidates[i].t.z());
    }
    if (best < 0 || sc.good > scored[best].good) best = static_cast<int>(i);
  }
  if (best < 0) return fail("no solution in front of both cameras");
  // Ambiguity. A plane seen under translation has two solutions that explain the views equally
  // well (the homography's mirror pair: the mirror's translation is the true plane normal and it
  // rotates the camera by about the baseline-over-depth angle). Among near-ties (within the
  // ambiguity ratio) take the motion that rotates least, if it rotates clearly less (at most half
  // the next one's rotation, or under 1 degree less): nearby video frames rotate little. Any
  // other near-tie is refused and the caller waits for more parallax (ORB-SLAM).
  auto distinct = [&](size_t i, size_t j) {
    const double rot_deg =
        Eigen::AngleAxisd(candidates[i].R.transpose() * candidates[j].R).angle() * 180 / M_PI;
    const double t_deg =
        std::acos(std::clamp(candidates[i].t.dot(candidates[j].t), -1.0, 1.0)) * 180 / M_PI;
    return rot_deg >= 1.0 || t_deg >= 10.0;
  };
  auto rotation_deg = [&](size_t i) {
    return Eigen::AngleAxisd(candidates[i].R).angle() * 180 / M_PI;
  };
  std::vector<size_t> ties;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (scored[i].good > o.ambiguity_ratio * scored[best].good) ties.push_back(i);
  }
  std::sort(ties.begin(), ties.end(),
            [&](size_t a, size_t b) { return rotation_deg(a) < rotation_deg(b); });
  const size_t least = ties.front();
  for (size_t i : ties) {
    if (!distinct(i, least)) continue;
    const double r_least = rotation_deg(least), r_other = rotation_deg(i);
    if (!(r_least <= 0.5 * r_other || r_least + 1.0 <= r_other)) return fail("ambiguous motion");
  }
  best = static_cast<int>(least);
  const Scored& chosen = scored[best];
  if (chosen.good < o.min_triangulated) return fail("too few triangulated points");
  if (chosen.good < o.min_good_fraction * n_inliers) return fail("too few inliers triangulate");
  if (chosen.parallax < o.min_parallax_deg) return fail("too little parallax");
  {
    std::vector<Eigen::Vector2d> a1, a2;
    for (size_t i = 0; i < n; ++i) {
      if (chosen.flags[i]) a1.push_back(uv1[i]), a2.push_back(uv2[i]);
    }
    if (RotationOnlyResidualPx(K, a1, a2) < o.min_translation_parallax_px * o.sigma_px) {
      return fail("the views differ by a rotation only (static or rotating camera)");
    }
  }
  result.T_cam2_cam1.linear() = candidates[best].R;
  result.T_cam2_cam1.translation() = candidates[best].t;
  result.p_cam1 = chosen.points;
  result.triangulated = chosen.flags;
  result.median_parallax_deg = chosen.parallax;
  result.good = chosen.good;
  return result;
}

}  // namespace egoexo::slam::internal
