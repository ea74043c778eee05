// Pure geometry of the SLAM against ground truth: triangulation, the pose-only optimisation and
// its analytic Jacobian (checked numerically), and two-view initialisation (H and F cases).
#include "../src/geometry.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <random>

namespace egoexo::slam::internal {
namespace {

PinholeIntrinsics TestK() { return PinholeIntrinsics::FromHorizontalFov(80, 640, 480); }

Isometry3 Pose(const Eigen::Vector3d& rotvec, const Eigen::Vector3d& t) {
  Isometry3 T = Isometry3::Identity();
  if (rotvec.norm() > 0)
    T.linear() = Eigen::AngleAxisd(rotvec.norm(), rotvec.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

TEST(Geometry, TriangulateRecoversPoint) {
  const PinholeIntrinsics K = TestK();
  const Isometry3 T1 = Isometry3::Identity();
  const Isometry3 T2 = Pose({0.02, -0.05, 0.01}, {-0.3, 0.02, 0.05});
  const Eigen::Vector3d p(0.4, -0.2, 3.0);
  const auto q = Triangulate(K, T1, T2, K.Project(T1 * p), K.Project(T2 * p));
  ASSERT_TRUE(q.has_value());
  EXPECT_LT((*q - p).norm(), 1e-9);
}

TEST(Geometry, PoseJacobianMatchesNumericalDerivative) {
  const PinholeIntrinsics K = TestK();
  const Isometry3 T = Pose({0.1, -0.2, 0.05}, {0.3, -0.1, 0.2});
  const Eigen::Vector3d p(0.5, 0.3, 2.5);
  const Eigen::Vector2d uv(300, 200);
  Eigen::Vector2d r;
  Eigen::Matrix<double, 2, 6> J;
  ASSERT_TRUE(PoseResidual(K, T, p, uv, &r, &J));
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d[k] = 1e-6;
    Eigen::Vector2d rp, rm;
    PoseResidual(K, ExpSE3(d) * T, p, uv, &rp, nullptr);
    PoseResidual(K, ExpSE3(-d) * T, p, uv, &rm, nullptr);
    const Eigen::Vector2d numeric = (rp - rm) / 2e-6;
    EXPECT_LT((numeric - J.col(k)).norm(), 1e-4 * (1 + numeric.norm())) << "column " << k;
  }
}

TEST(Geometry, ExpOfSmallRotationIsARotation) {
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.1, 0.2, 0.3, 1e-12, 0, 0;
  const Isometry3 T = ExpSE3(xi);
  EXPECT_LT((T.linear() * T.linear().transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((T.translation() - xi.head<3>()).norm(), 1e-9);
}

TEST(Geometry, LogInvertsExpAndScaledMotionsCompose) {
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.3, -0.2, 0.5, 0.2, -0.4, 0.1;  // a screw motion: translation and 0.46 rad
  const Isometry3 T = ExpSE3(xi);
  EXPECT_LT((LogSE3(T) - xi).norm(), 1e-12);
  xi.tail<3>() *= 1e-9;  // the small-angle branches (ExpSE3's first-order R is not quite one)
  EXPECT_LT((LogSE3(ExpSE3(xi)) - xi).norm(), 1e-9);
  // Carried on at the same twist: twice as long is T twice, half as long twice is T.
  EXPECT_LT(((ScaleMotion(T, 2).matrix() - (T * T).matrix())).norm(), 1e-12);
  const Isometry3 half = ScaleMotion(T, 0.5);
  EXPECT_LT(((half * half).matrix() - T.matrix()).norm(), 1e-12);
  EXPECT_LT((ScaleMotion(T, 1).matrix() - T.matrix()).norm(), 1e-12);
}

// Scene points and two views; returns matched pixels with Gaussian noise.
void MakeScene(bool planar, const Isometry3& T21, double noise_px, std::vector<Eigen::Vector3d>* p1,
               std::vector<Eigen::Vector2d>* uv1, std::vector<Eigen::Vector2d>* uv2) {
  const PinholeIntrinsics K = TestK();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> n(0, noise_px);
  while (p1->size() < 400) {
    Eigen::Vector3d p(1.5 * u(rng), 1.0 * u(rng), planar ? 0 : 0.6 * u(rng));
    p.z() += 2.5 + 0.3 * p.y();  // a tilted floor in front of the camera
    const Eigen::Vector3d q = T21 * p;
    if (q.z() <= 0.1) continue;
    const Eigen::Vector2d a = K.Project(p), b = K.Project(q);
    if (!K.Contains(a) || !K.Contains(b)) continue;
    p1->push_back(p);
    uv1->push_back(a + Eigen::Vector2d(n(rng), n(rng)));
    uv2->push_back(b + Eigen::Vector2d(n(rng), n(rng)));
  }
}

void ExpectTwoView(bool planar) {
  const Isometry3 T21 = Pose({0.01, 0.08, -0.02}, {-0.25, 0.03, -0.05});
  std::vector<Eigen::Vector3d> p1;
  std::vector<Eigen::Vector2d> uv1, uv2;
  MakeScene(planar, T21, 0.5, &p1, &uv1, &uv2);
  const char* why = "";
  const auto r = ReconstructTwoView(TestK(), uv1, uv2, TwoViewOptions{}, &why);
  ASSERT_TRUE(r.has_value()) << why;
  EXPECT_EQ(r->used_homography, planar) << "score ratio " << r->score_ratio_h;
  const double angle =
      Eigen::AngleAxisd(r->T_cam2_cam1.linear().transpose() * T21.linear()).angle();
  EXPECT_LT(angle * 180 / M_PI, 0.6);  // before the bundle adjustment that follows it
  const double cos_t =
      r->T_cam2_cam1.translation().normalized().dot(T21.translation().normalized());
  EXPECT_GT(cos_t, 0.995);
  // Points up to the unknown scale |t|.
  const double s = T21.translation().norm();
  double err = 0;
  int n = 0;
  for (size_t i = 0; i < p1.size(); ++i) {
    if (!r->triangulated[i]) continue;
    err += (r->p_cam1[i] * s - p1[i]).norm() / p1[i].norm();
    ++n;
  }
  EXPECT_GT(n, 300);
  EXPECT_LT(err / n, 0.06);
}

TEST(Geometry, TwoViewPlanarSceneTakesHomography) { ExpectTwoView(true); }
TEST(Geometry, TwoViewGeneralSceneTakesFundamental) { ExpectTwoView(false); }

TEST(Geometry, TwoViewRefusesAStaticCamera) {
  std::vector<Eigen::Vector3d> p1;
  std::vector<Eigen::Vector2d> uv1, uv2;
  MakeScene(false, Pose({0.0, 0.002, 0}, {0.002, 0, 0}), 0.5, &p1, &uv1, &uv2);
  EXPECT_FALSE(ReconstructTwoView(TestK(), uv1, uv2, TwoViewOptions{}).has_value());
}

TEST(Geometry, PoseOptimisationConvergesAndRejectsOutliers) {
  const PinholeIntrinsics K = TestK();
  const Isometry3 T_true = Pose({0.05, -0.1, 0.02}, {0.2, 0.1, -0.3});
  std::vector<PoseObservation> obs;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p_cam(u(rng), 0.7 * u(rng), 3 + u(rng));
    PoseObservation o{T_true.inverse() * p_cam, K.Project(p_cam), 1.0};
    if (i % 10 == 0) o.uv += Eigen::Vector2d(25, -30);  // 10 % gross outliers
    obs.push_back(o);
  }
  Isometry3 T = Pose({0.08, -0.05, 0.0}, {0.25, 0.05, -0.2});  // a rough guess
  std::vector<bool> outlier;
  const int inliers = OptimizePose(K, obs, PoseOptimizationOptions{}, &T, &outlier);
  EXPECT_EQ(inliers, 180);
  for (int i = 0; i < 200; ++i) EXPECT_EQ(outlier[i], i % 10 == 0) << i;
  EXPECT_LT((T.translation() - T_true.translation()).norm(), 1e-6);
}

}  // namespace
}  // namespace egoexo::slam::internal

#include "../src/bundle_adjustment.h"

namespace egoexo::slam::internal {
namespace {

// Local bundle adjustment against ground truth: three keyframes see 300 points; the first two
// are fixed (the gauge), the third and the points start perturbed and must come back.
TEST(BundleAdjustment, RecoversPerturbedKeyframeAndPoints) {
  const PinholeIntrinsics K = TestK();
  const ScalePyramid pyramid = ScalePyramid::Make(8, 1.2);
  Map map;
  std::vector<Isometry3> truth = {Isometry3::Identity(), Pose({0, 0.02, 0}, {-0.2, 0, 0}),
                                  Pose({0.01, 0.04, 0}, {-0.4, 0.02, 0.03})};
  auto features = std::make_shared<Features>();
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> p_true;
  for (int i = 0; i < 300; ++i) p_true.push_back({1.5 * u(rng), u(rng), 3 + u(rng)});
  for (int k = 0; k < 3; ++k) {
    auto kf = std::make_unique<KeyFrame>();
    kf->id = k;
    auto f = std::make_shared<Features>();
    for (const auto& p : p_true) {
      const Eigen::Vector2d uv = K.Project(truth[k] * p);
      cv::KeyPoint kp(static_cast<float>(uv.x()), static_cast<float>(uv.y()), 31);
      kp.octave = 0;
      f->keypoints.push_back(kp);
      f->un.push_back(uv);
    }
    f->descriptors = cv::Mat::zeros(300, 32, CV_8U);
    kf->features = f;
    kf->points.assign(300, nullptr);
    kf->T_cam_world = k == 2 ? Pose({0.02, 0.05, -0.01}, {-0.37, 0.05, 0.0}) : truth[k];
    kf->fixed = k < 2;
    map.keyframes.push_back(std::move(kf));
  }
  for (int i = 0; i < 300; ++i) {
    auto p = std::make_shared<MapPoint>();
    p->id = i + 1;
    p->p_world = p_true[i] + 0.02 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    map.points.insert(p);
    for (auto& kf : map.keyframes) map.AddObservation(p, kf.get(), i);
    map.UpdatePointStatistics(p.get(), pyramid);
  }
  BundleAdjustmentOptions options;
  options.iterations = 20;
  const auto report = BundleAdjust(K, pyramid, &map, {map.keyframes[2].get()}, options, nullptr);
  EXPECT_LT(report.final_rms_px, 1e-3);
  const Isometry3& T = map.keyframes[2]->T_cam_world;
  EXPECT_LT((T.translation() - truth[2].translation()).norm(), 1e-4);
  EXPECT_LT(Eigen::AngleAxisd(T.linear() * truth[2].linear().transpose()).angle(), 1e-5);
  double worst = 0;
  for (const auto& p : map.points) worst = std::max(worst, (p->p_world - p_true[p->id - 1]).norm());
  EXPECT_LT(worst, 1e-3);
}

}  // namespace
}  // namespace egoexo::slam::internal

namespace egoexo::slam::internal {
namespace {

TEST(Geometry, IsometryFromCvTakesAMatrixOrARodriguesVector) {
  const cv::Mat rvec = (cv::Mat_<double>(3, 1) << 0, 0, M_PI / 2);
  const cv::Mat t = (cv::Mat_<double>(3, 1) << 1, 2, 3);
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  for (const cv::Mat& rotation : {rvec, R}) {
    const Isometry3 T = IsometryFromCv(rotation, t);
    // 90 deg about z: x goes to y.
    EXPECT_NEAR((T.linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 0,
                1e-12);
    EXPECT_NEAR((T.translation() - Eigen::Vector3d(1, 2, 3)).norm(), 0, 1e-12);
  }
}

}  // namespace
}  // namespace egoexo::slam::internal
