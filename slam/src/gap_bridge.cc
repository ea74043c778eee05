#include "gap_bridge.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "egoexo/common/error.h"
#include "geometry.h"

namespace egoexo::slam::internal {
namespace {

struct BlobFeatures {
  std::vector<cv::KeyPoint> keypoints;
  std::vector<Eigen::Vector2d> un;  // undistorted pixels of K (NaN: none)
  cv::Mat descriptors;              // N x 61, CV_8U (AKAZE's MLDB)
};

// (index in a, index in b) pairs passing Lowe's ratio test.
std::vector<std::pair<int, int>> MatchRatio(const BlobFeatures& a, const BlobFeatures& b,
                                            double ratio) {
  std::vector<std::pair<int, int>> out;
  if (a.descriptors.rows < 2 || b.descriptors.rows < 2) return out;
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_HAMMING).knnMatch(a.descriptors, b.descriptors, knn, 2);
  for (const auto& m : knn) {
    if (m.size() < 2 || m[0].distance >= ratio * m[1].distance) continue;
    if (!a.un[m[0].queryIdx].allFinite() || !b.un[m[0].trainIdx].allFinite()) continue;
    out.emplace_back(m[0].queryIdx, m[0].trainIdx);
  }
  return out;
}

}  // namespace

struct GapBridge::Impl {
  Calibration calibration;
  cv::Mat mask;
  GapBridgeOptions options;
  cv::Ptr<cv::AKAZE> akaze;
  // The last frames' features, by frame id; shared, so that a frame evicted while a placement
  // still uses it stays alive.
  std::map<uint64_t, std::shared_ptr<const BlobFeatures>> cache;

  BlobFeatures Extract(const cv::Mat& gray) const {
    BlobFeatures f;
    // At most max_width_px wide: AKAZE's nonlinear scale space and the brute-force matching of
    // its blobs grow with the area (SUBVO at 1280x720: 15 thousand blobs, ~1.5 s a frame with
    // the matching; at 640x360 3 thousand).
    const double scale = std::min(1.0, static_cast<double>(options.max_width_px) / gray.cols);
    cv::Mat small = gray, small_mask = mask;
    if (scale < 1) {
      cv::resize(gray, small, cv::Size(), scale, scale, cv::INTER_AREA);
      if (!mask.empty()) cv::resize(mask, small_mask, small.size(), 0, 0, cv::INTER_NEAREST);
    }
    akaze->detectAndCompute(small, small_mask, f.keypoints, f.descriptors);
    std::vector<Eigen::Vector2d> uv;  // full-resolution pixels (pixel centres scale about 0.5)
    uv.reserve(f.keypoints.size());
    for (const cv::KeyPoint& kp : f.keypoints) {
      uv.emplace_back((kp.pt.x + 0.5) / scale - 0.5, (kp.pt.y + 0.5) / scale - 0.5);
    }
    f.un = calibration.UndistortToPixels(uv);
    return f;
  }
  std::shared_ptr<const BlobFeatures> Cached(const BridgeFrame& frame) {
    auto it = cache.find(frame.id);
    if (it != cache.end()) return it->second;
    while (cache.size() >= 3) cache.erase(cache.begin());  // the oldest id
    return cache[frame.id] = std::make_shared<const BlobFeatures>(Extract(frame.gray));
  }
};

GapBridge::GapBridge(const Calibration& calibration, const cv::Mat& mask,
                     const GapBridgeOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->calibration = calibration;
  impl_->mask = mask;
  impl_->options = options;
  impl_->akaze = cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB, 0, 3,
                                   static_cast<float>(options.akaze_threshold));
}

GapBridge::~GapBridge() = default;

void GapBridgeOptions::Check() const {
  auto fail = [](const char* what) { throw InputError(std::string("gap bridge: ") + what); };
  if (!(akaze_threshold > 0)) fail("akaze_threshold must be > 0");
  if (max_width_px < 160) fail("max_width_px must be >= 160");
  if (!(ratio > 0 && ratio <= 1)) fail("ratio must be in (0, 1]");
  if (!(max_error_px > 0)) fail("max_error_px must be > 0");
  if (!(min_parallax_deg >= 0)) fail("min_parallax_deg must be >= 0");
  if (min_points < 6 || min_inliers < 6) fail("min_points and min_inliers must be >= 6");
  if (min_scale_points < 1) fail("min_scale_points must be >= 1");
  if (!(max_scale_spread > 0)) fail("max_scale_spread must be > 0");
}

std::optional<GapBridge::Placed> GapBridge::Locate(const BridgeFrame& before,
                                                   const BridgeFrame& last, uint64_t cur_id,
                                                   const cv::Mat& gray_cur, const char** why) {
  try {
    return LocateOrThrow(before, last, cur_id, gray_cur, why);
  } catch (const cv::Exception&) {
    // No exception crosses into the tracking thread's caller; the frame is simply not placed.
    impl_->cache.erase(cur_id);
    *why = "OpenCV error (degenerate image or matches)";
    return std::nullopt;
  }
}

std::optional<GapBridge::Placed> GapBridge::LocateOrThrow(const BridgeFrame& before,
                                                          const BridgeFrame& last, uint64_t cur_id,
                                                          const cv::Mat& gray_cur,
                                                          const char** why) {
  Impl& s = *impl_;
  const GapBridgeOptions& o = s.options;
  const PinholeIntrinsics& K = s.calibration.K;
  // The current frame is cached too: it is the next call's last frame when it gets a pose.
  const std::shared_ptr<const BlobFeatures> before_features = s.Cached(before);
  const std::shared_ptr<const BlobFeatures> last_features = s.Cached(last);
  const std::shared_ptr<const BlobFeatures> cur_features =
      s.Cached({cur_id, gray_cur, Isometry3::Identity()});
  const BlobFeatures &fb = *before_features, &fl = *last_features, &fc = *cur_features;
  // AKAZE points of the last frame triangulated with the one before (map units, world frame).
  std::map<int, Eigen::Vector3d> p_world_of;  // last-frame keypoint -> point
  const double max_err2 = o.max_error_px * o.max_error_px;
  const double min_cos = std::cos(o.min_parallax_deg * M_PI / 180);
  const Eigen::Vector3d c_before = before.T_cam_world.inverse().translation();
  const Eigen::Vector3d c_last = last.T_cam_world.inverse().translation();
  for (const auto& [ib, il] : MatchRatio(fb, fl, o.ratio)) {
    const std::optional<Eigen::Vector3d> p =
        Triangulate(K, before.T_cam_world, last.T_cam_world, fb.un[ib], fl.un[il]);
    if (!p) continue;
    const Eigen::Vector3d pb = before.T_cam_world * *p, pl = last.T_cam_world * *p;
    if (pb.z() <= 0 || pl.z() <= 0) continue;
    if ((K.Project(pb) - fb.un[ib]).squaredNorm() > max_err2) continue;
    if ((K.Project(pl) - fl.un[il]).squaredNorm() > max_err2) continue;
    if ((*p - c_before).normalized().dot((*p - c_last).normalized()) > min_cos) continue;
    p_world_of[il] = *p;
  }
  const std::vector<std::pair<int, int>> matches = MatchRatio(fl, fc, o.ratio);
  const cv::Matx33d cv_k = CameraMatrix(K);
  // First PnP on the triangulated points: the whole pose at once.
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const auto& [il, ic] : matches) {
    const auto it = p_world_of.find(il);
    if (it == p_world_of.end()) continue;
    object.emplace_back(it->second.x(), it->second.y(), it->second.z());
    image.emplace_back(fc.un[ic].x(), fc.un[ic].y());
  }
  if (static_cast<int>(object.size()) >= o.min_points) {
    cv::Mat rvec, tvec;
    std::vector<int> inliers;
    if (cv::solvePnPRansac(object, image, cv_k, cv::noArray(), rvec, tvec, false, 1000,
                           o.max_error_px, 0.999, inliers, cv::SOLVEPNP_EPNP) &&
        static_cast<int>(inliers.size()) >= o.min_inliers) {
      *why = "placed by PnP";
      return Placed{IsometryFromCv(rvec, tvec), true};
    }
  }
  // Then two-view geometry between the last frame and this one (rotation and the direction of
  // motion need no 3D points), the step's length from the triangulated points' depths in the
  // last frame against the same points triangulated over the unit step. After a long gap a
  // point triangulated over a short baseline is too uncertain in depth for PnP's 2 px (SUBVO,
  // frames 88-89, 13 s apart), but its depth is still good to a few per cent. The candidates:
  // the essential matrix's motion, and the homography's decompositions (a flat floor alone
  // leaves the essential matrix undetermined); the one whose points' depths agree best wins.
  if (static_cast<int>(matches.size()) < o.min_inliers) {
    *why = "too few AKAZE matches";
    return std::nullopt;
  }
  std::vector<cv::Point2d> uv_last, uv_cur;
  for (const auto& [il, ic] : matches) {
    uv_last.emplace_back(fl.un[il].x(), fl.un[il].y());
    uv_cur.emplace_back(fc.un[ic].x(), fc.un[ic].y());
  }
  struct Candidate {
    Isometry3 T_cur_last;  // unit translation
    cv::Mat inliers;       // per match
    const char* what;
  };
  std::vector<Candidate> candidates;
  const auto to_iso = [](const cv::Mat& R, const cv::Mat& t) {
    Isometry3 T = IsometryFromCv(R, t);
    T.translation().normalize();
    return T;
  };
  {
    cv::Mat mask;
    const cv::Mat E =
        cv::findEssentialMat(uv_last, uv_cur, cv_k, cv::RANSAC, 0.999, o.max_error_px, mask);
    if (E.rows == 3 && E.cols == 3) {
      cv::Mat R, t;
      if (cv::recoverPose(E, uv_last, uv_cur, cv_k, R, t, mask) >= o.min_inliers)
        candidates.push_back({to_iso(R, t), mask, "placed by the essential matrix"});
    }
  }
  {
    cv::Mat mask;
    const cv::Mat H = cv::findHomography(uv_last, uv_cur, cv::RANSAC, o.max_error_px, mask);
    if (!H.empty() && cv::countNonZero(mask) >= o.min_inliers) {
      std::vector<cv::Mat> Rs, ts, normals;
      cv::decomposeHomographyMat(H, cv_k, Rs, ts, normals);
      for (size_t k = 0; k < Rs.size(); ++k) {
        if (cv::norm(ts[k]) > 1e-9) {
          candidates.push_back({to_iso(Rs[k], ts[k]), mask, "placed by the homography"});
        }
      }
    }
  }
  if (candidates.empty()) {
    *why = "no two-view geometry of the AKAZE matches";
    return std::nullopt;
  }
  // Each candidate's scale (map units per unit step) and how far its points' ratios spread
  // about it (the median relative deviation).
  double best_spread = std::numeric_limits<double>::infinity(), best_scale = 0;
  const Candidate* best = nullptr;
  for (const Candidate& c : candidates) {
    std::vector<double> ratio;
    for (size_t k = 0; k < matches.size(); ++k) {
      if (!c.inliers.at<uchar>(static_cast<int>(k))) continue;
      const auto it = p_world_of.find(matches[k].first);
      if (it == p_world_of.end()) continue;
      const std::optional<Eigen::Vector3d> p_last =
          Triangulate(K, Isometry3::Identity(), c.T_cur_last, fl.un[matches[k].first],
                      fc.un[matches[k].second]);
      if (!p_last || p_last->z() <= 0) continue;
      const double depth_map = (last.T_cam_world * it->second).z();
      if (depth_map > 0) ratio.push_back(depth_map / p_last->z());
    }
    if (static_cast<int>(ratio.size()) < o.min_scale_points) continue;
    std::nth_element(ratio.begin(), ratio.begin() + ratio.size() / 2, ratio.end());
    const double scale = ratio[ratio.size() / 2];
    std::vector<double> spread;
    for (double r : ratio) spread.push_back(std::abs(r / scale - 1));
    std::nth_element(spread.begin(), spread.begin() + spread.size() / 2, spread.end());
    if (spread[spread.size() / 2] < best_spread) {
      best_spread = spread[spread.size() / 2];
      best_scale = scale;
      best = &c;
    }
  }
  if (!best) {
    *why = "too few triangulated points among the two-view inliers";
    return std::nullopt;
  }
  if (best_spread > o.max_scale_spread) {  // half of the depths within it of the median
    *why = "the triangulated points' depths disagree on the step's length";
    return std::nullopt;
  }
  Isometry3 T_cur_last = best->T_cur_last;
  T_cur_last.translation() *= best_scale;
  *why = best->what;
  return Placed{T_cur_last * last.T_cam_world, false};
}

}  // namespace egoexo::slam::internal
