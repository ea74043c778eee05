// Tracking a frame in the current map: the motion model (every prediction tried, the best
// kept), the reference keyframe, relocalisation against stored keyframes, and the local map
// matched by projection with pose-only optimisation (docs/SLAM.md, "Pipeline").

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "bundle_adjustment.h"
#include "geometry.h"
#include "slam_system_impl.h"

namespace egoexo::slam {

cv::Mat Thumbnail(const cv::Mat& gray) {
  cv::Mat small, blurred;
  cv::resize(gray, small, cv::Size(64, 48), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(small, blurred, cv::Size(5, 5), 1.5);
  cv::Mat f;
  blurred.convertTo(f, CV_32F);
  cv::Scalar mean, stddev;
  cv::meanStdDev(f, mean, stddev);
  f = (f - mean[0]) / std::max(1.0, stddev[0]);  // zero-mean, unit variance: robust to lighting
  return f;
}

namespace {

// Calls fn(i, point) for each keypoint matched to a map point, dropping the matches to points
// culled since.
template <typename Fn>
void ForEachMatch(Frame& cur, Fn fn) {
  for (size_t i = 0; i < cur.points.size(); ++i) {
    const MapPointPtr& p = cur.points[i];
    if (!p) continue;
    if (p->bad) {
      cur.points[i] = nullptr;
      continue;
    }
    fn(i, *p);
  }
}

}  // namespace

int SlamSystem::Impl::OptimizeFramePose(Frame& cur) {
  std::vector<PoseObservation> obs;
  std::vector<int> index;
  const Features& f = *cur.features;
  ForEachMatch(cur, [&](size_t i, const MapPoint& p) {
    obs.push_back({p.p_world, f.un[i], pyramid.inv_sigma2[f.keypoints[i].octave]});
    index.push_back(static_cast<int>(i));
  });
  std::vector<bool> outlier;
  const int inliers = OptimizePose(K, obs, PoseOptimizationOptions{}, &cur.T_cam_world, &outlier);
  for (size_t k = 0; k < index.size(); ++k) cur.outlier[index[k]] = outlier[k];
  return inliers;
}

int SlamSystem::Impl::ClassifyAtPose(Frame& cur) {
  const PoseOptimizationOptions chi2;
  const Features& f = *cur.features;
  int inliers = 0;
  ForEachMatch(cur, [&](size_t i, const MapPoint& p) {
    const Eigen::Vector3d p_cam = cur.T_cam_world * p.p_world;
    const double e2 = p_cam.z() > 0 ? (K.Project(p_cam) - f.un[i]).squaredNorm() *
                                          pyramid.inv_sigma2[f.keypoints[i].octave]
                                    : INFINITY;
    cur.outlier[i] = !(e2 <= chi2.chi2_threshold);
    inliers += !cur.outlier[i];
  });
  return inliers;
}

std::vector<ProjectionQuery> SeenPointQueries(const std::vector<MapPointPtr>& points,
                                              const Features& features,
                                              const std::vector<bool>* outlier) {
  std::vector<ProjectionQuery> queries;
  for (size_t i = 0; i < points.size(); ++i) {
    const MapPointPtr& p = points[i];
    if (p && !p->bad && !(outlier && (*outlier)[i]))
      queries.push_back({p, features.keypoints[i].octave, features.keypoints[i].angle});
  }
  return queries;
}

int MatchedPoints(const Frame& f) {
  return static_cast<int>(
      std::count_if(f.points.begin(), f.points.end(), [](const MapPointPtr& p) { return p; }));
}

void DropOutliers(Frame& cur) {
  for (size_t i = 0; i < cur.points.size(); ++i) {
    if (cur.outlier[i]) {
      cur.points[i] = nullptr;
      cur.outlier[i] = false;
    }
  }
}

// Frames that come unevenly (a live camera drops frames while SLAM is busy; sparse video has
// gaps): when this frame's interval differs from the velocity's by more than this fraction, the
// velocity carried over this interval is a prediction too ...
constexpr double kUnevenIntervalFraction = 0.25;
// ... up to this many times the velocity's interval (further on, a stop is as likely as going on).
constexpr double kMaxVelocityStretch = 30;

bool SlamSystem::Impl::TrackWithMotionModel(Frame& cur) {
  if (!have_last) return false;
  // Predictions: no motion, constant velocity (ORB-SLAM's only one) and the velocity over this
  // frame's interval; the one whose pose optimisation keeps most inliers wins. On repetitive
  // texture (sand, tiles, road) a wrong prediction finds look-alike matches in its window that
  // confirm it, so none may be taken just because it found enough. Measured in docs/SLAM.md
  // ("Several predictions", "The velocity over this frame's time too").
  std::vector<Isometry3> predictions{last.T_cam_world};
  if (velocity_valid) {
    predictions.push_back(velocity * last.T_cam_world);
    const double ratio = velocity_dt_s > 0 ? (cur.t_s - last.t_s) / velocity_dt_s : 1;
    if (std::abs(ratio - 1) > kUnevenIntervalFraction && ratio > 0 && ratio < kMaxVelocityStretch) {
      predictions.push_back(ScaleMotion(velocity, ratio) * last.T_cam_world);
    }
  }
  return TrackFromPredictions(predictions, 10, cur);
}

bool SlamSystem::Impl::TrackFromPredictions(const std::vector<Isometry3>& predictions,
                                            int min_inliers, Frame& cur) {
  // The 15 then 30 px windows around a motion prediction cover a car at 10 Hz.
  return TrackFromPredictions(predictions, min_inliers,
                              SeenPointQueries(last.points, *last.features, &last.outlier), 15.0,
                              cur);
}

bool SlamSystem::Impl::TrackFromPredictions(const std::vector<Isometry3>& predictions,
                                            int min_inliers,
                                            const std::vector<ProjectionQuery>& queries,
                                            double radius_px, Frame& cur) {
  Frame best;
  int best_inliers = -1;
  for (const Isometry3& prediction : predictions) {
    Frame trial = cur;
    trial.T_cam_world = prediction;
    trial.Reset(cur.features->size());
    int n = SearchByProjection(K, pyramid, queries, radius_px, 0.9, true, &trial);
    if (n < 20) {
      trial.Reset(cur.features->size());
      n = SearchByProjection(K, pyramid, queries, 2 * radius_px, 0.9, true, &trial);
    }
    if (n < 20) continue;
    const int inliers = OptimizeFramePose(trial);
    DropOutliers(trial);
    if (inliers > best_inliers) {
      best_inliers = inliers;
      best = std::move(trial);
    }
  }
  if (best_inliers < min_inliers) return false;
  cur = std::move(best);
  return true;
}

// Matches a keyframe's mapped keypoints to a frame's keypoints by descriptor: (frame keypoint,
// keyframe keypoint) pairs. The ratio test is taken among the frame's keypoints (each map
// point's best against its second best match in the frame), not among the keyframe's mapped
// keypoints: on periodic texture (tiles, grating) a look-alike of a map point in the frame is
// what makes a match ambiguous, and a small train set of mapped keypoints hides it. Measured on
// SUBVO's tiled pool after a loss: a quarter of the matches were geometrically consistent the
// other way round.
static std::vector<std::pair<int, int>> MatchKeyFrame(const KeyFrame& kf, const Features& f,
                                                      double ratio) {
  std::vector<int> kp_index;
  cv::Mat query;
  for (size_t i = 0; i < kf.points.size(); ++i) {
    const MapPointPtr& p = kf.points[i];
    if (p && !p->bad) {
      kp_index.push_back(static_cast<int>(i));
      query.push_back(kf.features->descriptors.row(static_cast<int>(i)));
    }
  }
  std::vector<std::pair<int, int>> out;
  for (const auto& [qi, ti] : MatchRatio(query, f.descriptors, ratio, kDescriptorHigh)) {
    out.emplace_back(ti, kp_index[qi]);
  }
  return out;
}

bool SlamSystem::Impl::TrackReferenceKeyFrame(Frame& cur) {
  if (!reference_kf || reference_kf->bad || !have_last) return false;
  const auto matches = MatchKeyFrame(*reference_kf, *cur.features, 0.7);
  if (matches.size() < 15) return false;
  cur.Reset(cur.features->size());
  for (const auto& [fi, ki] : matches) cur.points[fi] = reference_kf->points[ki];
  cur.T_cam_world = last.T_cam_world;
  const int inliers = OptimizeFramePose(cur);
  DropOutliers(cur);
  return inliers >= 10;
}

bool SlamSystem::Impl::Relocalize(Frame& cur) {
  const cv::Mat thumbnail = Thumbnail(cur.gray);
  std::vector<std::pair<double, KeyFrame*>> candidates;
  for (KeyFrame* kf : map->GoodKeyFrames()) {
    if (kf->thumbnail.empty()) continue;
    candidates.emplace_back(cv::norm(kf->thumbnail, thumbnail, cv::NORM_L2SQR), kf);
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  if (candidates.size() > static_cast<size_t>(options.reloc_candidates)) {
    candidates.resize(options.reloc_candidates);
  }
  const Features& f = *cur.features;
  for (const auto& [score, kf] : candidates) {
    (void)score;
    const auto matches = MatchKeyFrame(*kf, f, 0.75);
    if (DebugLog()) {
      std::fprintf(stderr, "[reloc] frame %lu: keyframe %lu (frame %lu): %zu matches\n",
                   (unsigned long)cur.id, (unsigned long)kf->id, (unsigned long)kf->frame_id,
                   matches.size());
    }
    if (matches.size() < 15) continue;
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (const auto& [fi, ki] : matches) {
      const Eigen::Vector3d& p = kf->points[ki]->p_world;
      object.emplace_back(p.x(), p.y(), p.z());
      image.emplace_back(f.un[fi].x(), f.un[fi].y());
    }
    const cv::Matx33d cv_k = CameraMatrix(K);
    cv::Mat rvec, tvec;
    std::vector<int> inliers;
    const bool solved =
        cv::solvePnPRansac(object, image, cv_k, cv::noArray(), rvec, tvec, false, 300,
                           4.0 * pyramid.noise_px, 0.99, inliers, cv::SOLVEPNP_EPNP);
    if (DebugLog()) {
      std::fprintf(stderr, "[reloc]   PnP %s, %zu inliers\n", solved ? "solved" : "failed",
                   inliers.size());
    }
    if (!solved || inliers.size() < 12) continue;
    cur.Reset(f.size());
    cur.T_cam_world = IsometryFromCv(rvec, tvec);
    for (int k : inliers) cur.points[matches[k].first] = kf->points[matches[k].second];
    int good = OptimizeFramePose(cur);
    DropOutliers(cur);
    if (DebugLog()) {
      std::fprintf(stderr, "[reloc]   PnP inliers %zu, after pose optimisation %d\n",
                   inliers.size(), good);
    }
    if (good < 10) continue;
    if (good < options.min_reloc_inliers) {
      // A guided search in the candidate's neighbourhood for more matches.
      std::vector<ProjectionQuery> queries;
      std::set<MapPoint*> have;
      for (const auto& p : cur.points) {
        if (p) have.insert(p.get());
      }
      std::vector<KeyFrame*> near = kf->BestCovisible(10);
      near.push_back(kf);
      for (KeyFrame* n : near) {
        for (const auto& p : n->points) {
          if (p && !p->bad && have.insert(p.get()).second) queries.push_back({p});
        }
      }
      SearchByProjection(K, pyramid, queries, 10.0, 0.9, false, &cur);
      good = OptimizeFramePose(cur);
      DropOutliers(cur);
    }
    if (DebugLog()) std::fprintf(stderr, "[reloc]   after guided search %d\n", good);
    if (good >= options.min_reloc_inliers) {
      reference_kf = kf;
      return true;
    }
  }
  return false;
}

int SlamSystem::Impl::TrackLocalMap(Frame& cur, bool just_relocalized, bool optimise_pose) {
  // Local keyframes: those sharing points with the frame, and their best neighbours.
  KeyFrameWeights counts;
  for (const auto& p : cur.points) {
    if (!p || p->bad) continue;
    for (const auto& [kf, index] : p->observations) {
      (void)index;
      ++counts[kf];
    }
  }
  if (counts.empty()) return 0;
  local_keyframes.clear();
  std::set<KeyFrame*> in_local;
  KeyFrame* best = nullptr;
  int best_count = 0;
  for (const auto& [kf, n] : counts) {
    if (kf->bad) continue;
    if (n > best_count) best_count = n, best = kf;
    local_keyframes.push_back(kf);
    in_local.insert(kf);
  }
  const size_t direct = local_keyframes.size();
  for (size_t i = 0; i < direct && local_keyframes.size() < 80; ++i) {
    for (KeyFrame* n : local_keyframes[i]->BestCovisible(10)) {
      if (in_local.insert(n).second) local_keyframes.push_back(n);
    }
  }
  if (best) reference_kf = best;
  // Local points not matched yet, projected into the frame.
  int before = 0;
  for (const auto& p : cur.points) {
    if (p) {
      p->local_map_frame = cur.id;
      ++p->visible;
      ++before;
    }
  }
  std::vector<ProjectionQuery> queries;
  const Eigen::Vector3d centre = cur.Centre();
  for (KeyFrame* kf : local_keyframes) {
    for (const auto& p : kf->points) {
      if (!p || p->bad || p->local_map_frame == cur.id) continue;
      p->local_map_frame = cur.id;
      const Eigen::Vector3d pc = cur.T_cam_world * p->p_world;
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d uv = K.Project(pc);
      if (uv.x() < 0 || uv.y() < 0 || uv.x() >= K.width || uv.y() >= K.height) continue;
      const Eigen::Vector3d po = p->p_world - centre;
      const double dist = po.norm();
      if (dist < 0.8 * p->min_distance || dist > 1.2 * p->max_distance) continue;
      const double view_cos = po.dot(p->normal) / dist;
      if (view_cos < 0.5) continue;
      ++p->visible;
      ProjectionQuery q{p};
      q.radius_factor = view_cos > 0.998 ? 2.5 : 4.0;
      queries.push_back(q);
    }
  }

  const int found =
      SearchByProjection(K, pyramid, queries, just_relocalized ? 2.0 : 1.0, 0.8, false, &cur);

  const int inliers = optimise_pose ? OptimizeFramePose(cur) : ClassifyAtPose(cur);
  const bool debug = DebugLog();
  if (debug) {
    std::fprintf(
        stderr, "[tracking] frame %lu: local kfs %zu, had %d, queries %zu, found %d, inliers %d\n",
        (unsigned long)cur.id, local_keyframes.size(), before, queries.size(), found, inliers);
  }
  for (size_t i = 0; i < cur.points.size(); ++i) {
    if (cur.points[i] && !cur.outlier[i]) ++cur.points[i]->found;
  }
  DropOutliers(cur);
  return inliers;
}

}  // namespace egoexo::slam
