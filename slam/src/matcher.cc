#include "matcher.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace egoexo::slam::internal {

std::vector<size_t> RotationInconsistent(const std::vector<float>& angle_diff_deg) {
  constexpr int kBins = 30;
  std::array<std::vector<size_t>, kBins> bins;
  for (size_t i = 0; i < angle_diff_deg.size(); ++i) {
    float a = angle_diff_deg[i];
    while (a < 0) a += 360.f;
    while (a >= 360.f) a -= 360.f;
    bins[std::min(kBins - 1, static_cast<int>(a * kBins / 360.f))].push_back(i);
  }
  std::array<int, kBins> order;
  for (int i = 0; i < kBins; ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return bins[a].size() > bins[b].size(); });
  // ORB-SLAM keeps the second and third bins only if they hold at least 10 % of the first.
  const size_t top = bins[order[0]].size();
  std::vector<size_t> drop;
  for (int k = 0; k < kBins; ++k) {
    const bool keep = k == 0 || (k < 3 && bins[order[k]].size() >= 0.1 * top);
    if (!keep) drop.insert(drop.end(), bins[order[k]].begin(), bins[order[k]].end());
  }
  return drop;
}

int SearchByProjection(const PinholeIntrinsics& K, const ScalePyramid& pyramid,
                       const std::vector<ProjectionQuery>& queries, double radius_px, double ratio,
                       bool check_rotation, Frame* frame) {
  const Features& f = *frame->features;
  const Isometry3& T = frame->T_cam_world;
  const Eigen::Vector3d centre = frame->Centre();
  std::vector<int> best_dist_of_kp(f.size(), 256);
  std::vector<int> made;  // keypoint indices matched here
  std::vector<float> angle_diff;
  for (const ProjectionQuery& q : queries) {
    const MapPoint& p = *q.point;
    if (p.bad) continue;
    const Eigen::Vector3d pc = T * p.p_world;
    if (pc.z() <= 0) continue;
    const Eigen::Vector2d uv(K.fx * pc.x() / pc.z() + K.cx, K.fy * pc.y() / pc.z() + K.cy);
    if (uv.x() < f.grid_min_u || uv.y() < f.grid_min_v ||
        uv.x() >= f.grid_min_u + f.grid_cols * f.grid_cell_px ||
        uv.y() >= f.grid_min_v + f.grid_rows * f.grid_cell_px) {
      continue;
    }
    int level = q.last_level;
    int min_level = -1, max_level = -1;
    if (level < 0) {
      const double dist = (p.p_world - centre).norm();
      if (p.max_distance > 0 && (dist < 0.8 * p.min_distance || dist > 1.2 * p.max_distance)) {
        continue;
      }
      level = p.PredictLevel(dist, pyramid);
      min_level = std::max(0, level - 1);
      max_level = level + 1;
    } else {
      min_level = std::max(0, level - 1);
      max_level = level + 1;
    }
    const double r = radius_px * q.radius_factor * pyramid.Window(level);
    const std::vector<int> cand = f.InArea(uv.x(), uv.y(), r, min_level, max_level);
    if (cand.empty()) continue;
    const uint8_t* d = p.descriptor.ptr<uint8_t>(0);
    int best = 256, second = 256, best_i = -1, best_level = -1, second_level = -1;
    for (int i : cand) {
      if (frame->points[i] && !frame->points[i]->bad) continue;
      const int dist = DescriptorDistance(d, f.descriptors.ptr<uint8_t>(i));
      if (dist < best) {
        second = best, second_level = best_level;
        best = dist, best_i = i, best_level = f.keypoints[i].octave;
      } else if (dist < second) {
        second = dist, second_level = f.keypoints[i].octave;
      }
    }
    if (best_i < 0 || best > kDescriptorHigh) continue;
    // Ratio test only between candidates at the same level (ORB-SLAM).
    if (ratio < 1.0 && best_level == second_level && best > ratio * second) continue;
    if (best >= best_dist_of_kp[best_i]) continue;
    best_dist_of_kp[best_i] = best;
    frame->points[best_i] = q.point;
    frame->outlier[best_i] = false;
    made.push_back(best_i);
    angle_diff.push_back(q.last_angle >= 0 ? f.keypoints[best_i].angle - q.last_angle : 0.f);
  }
  int count = static_cast<int>(made.size());
  if (check_rotation && !made.empty()) {
    for (size_t k : RotationInconsistent(angle_diff)) {
      frame->points[made[k]] = nullptr;
      --count;
    }
  }
  return count;
}

std::vector<std::pair<int, int>> MatchRatio(const cv::Mat& query, const cv::Mat& train,
                                            double ratio, int max_distance) {
  std::vector<std::pair<int, int>> out;
  if (query.empty() || train.empty()) return out;
  std::vector<int> best_q(train.rows, -1), best_d(train.rows, 257);
  for (int i = 0; i < query.rows; ++i) {
    const uint8_t* q = query.ptr<uint8_t>(i);
    int b = 256, s = 256, bj = -1;
    for (int j = 0; j < train.rows; ++j) {
      const int d = DescriptorDistance(q, train.ptr<uint8_t>(j));
      if (d < b)
        s = b, b = d, bj = j;
      else if (d < s)
        s = d;
    }
    if (bj < 0 || b > max_distance || b > ratio * s) continue;
    if (b < best_d[bj]) best_d[bj] = b, best_q[bj] = i;
  }
  for (int j = 0; j < train.rows; ++j) {
    if (best_q[j] >= 0) out.emplace_back(best_q[j], j);
  }
  return out;
}

std::vector<int> SearchForInitialization(const Features& ref, const Features& cur,
                                         std::vector<Eigen::Vector2d>* prev_uv, double radius_px) {
  std::vector<int> match(ref.size(), -1);
  std::vector<int> best_dist_of_cur(cur.size(), 257), owner(cur.size(), -1);
  for (size_t i = 0; i < ref.size(); ++i) {
    const int level = ref.keypoints[i].octave;
    const Eigen::Vector2d& p = (*prev_uv)[i];
    const uint8_t* d = ref.descriptors.ptr<uint8_t>(static_cast<int>(i));
    int best = 256, second = 256, best_j = -1;
    for (int j : cur.InArea(p.x(), p.y(), radius_px, level, level)) {
      const int dist = DescriptorDistance(d, cur.descriptors.ptr<uint8_t>(j));
      if (dist < best)
        second = best, best = dist, best_j = j;
      else if (dist < second)
        second = dist;
    }
    if (best_j < 0 || best > kDescriptorLow || best >= 0.9 * second) continue;
    if (best >= best_dist_of_cur[best_j]) continue;
    if (owner[best_j] >= 0) match[owner[best_j]] = -1;
    owner[best_j] = static_cast<int>(i);
    best_dist_of_cur[best_j] = best;
    match[i] = best_j;
  }
  std::vector<float> angle_diff;
  std::vector<size_t> which;
  for (size_t i = 0; i < match.size(); ++i) {
    if (match[i] < 0) continue;
    angle_diff.push_back(ref.keypoints[i].angle - cur.keypoints[match[i]].angle);
    which.push_back(i);
  }
  for (size_t k : RotationInconsistent(angle_diff)) match[which[k]] = -1;
  for (size_t i = 0; i < match.size(); ++i) {
    if (match[i] >= 0) (*prev_uv)[i] = cur.un[match[i]];
  }
  return match;
}

std::vector<std::pair<int, int>> SearchForTriangulation(const PinholeIntrinsics& K,
                                                        const ScalePyramid& pyramid,
                                                        const KeyFrame& kf1, const KeyFrame& kf2,
                                                        const std::vector<bool>& free1,
                                                        const std::vector<bool>& free2) {
  // F21 from the relative pose: x2^T F21 x1 = 0 in pixels.
  const Isometry3 T21 = kf2.T_cam_world * kf1.T_cam_world.inverse();
  Eigen::Matrix3d tx;
  const Eigen::Vector3d t = T21.translation();
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  Eigen::Matrix3d Km;
  Km << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1;
  const Eigen::Matrix3d Kinv = Km.inverse();
  const Eigen::Matrix3d F21 = Kinv.transpose() * tx * T21.linear() * Kinv;
  // Epipole of camera 1 in image 2: points too close to it are poorly triangulated.
  const Eigen::Vector3d c1_in_2 = T21.translation();
  Eigen::Vector2d epipole(1e9, 1e9);
  if (c1_in_2.z() > 1e-9) {
    epipole = {K.fx * c1_in_2.x() / c1_in_2.z() + K.cx, K.fy * c1_in_2.y() / c1_in_2.z() + K.cy};
  }
  const Features& f1 = *kf1.features;
  const Features& f2 = *kf2.features;
  std::vector<int> idx2;
  for (size_t j = 0; j < f2.size(); ++j) {
    if (free2[j]) idx2.push_back(static_cast<int>(j));
  }
  std::vector<int> best_for2(f2.size(), -1), best_d2(f2.size(), 257);
  std::vector<float> angle_diff;
  for (size_t i = 0; i < f1.size(); ++i) {
    if (!free1[i]) continue;
    const Eigen::Vector3d l = F21 * f1.un[i].homogeneous();
    const double norm = l.head<2>().squaredNorm();
    if (norm < 1e-18) continue;
    const uint8_t* d1 = f1.descriptors.ptr<uint8_t>(i);
    // Any point on the epipolar line triangulates with no reprojection error, so a wrong match
    // along it (sand grains, tiles) cannot be caught later: without a vocabulary to narrow the
    // candidates (ORB-SLAM), a ratio test against the second best along the line does it.
    int best = 256, second = 256, best_j = -1;
    const int level1 = f1.keypoints[i].octave;
    for (int j : idx2) {
      const int level2 = f2.keypoints[j].octave;
      if (std::abs(level2 - level1) > 1) continue;
      const double num = l.dot(f2.un[j].homogeneous());
      if (num * num / norm >= 3.84 * pyramid.sigma2[level2]) continue;
      if ((f2.un[j] - epipole).squaredNorm() < 100 * pyramid.scale[level2]) continue;
      const int d = DescriptorDistance(d1, f2.descriptors.ptr<uint8_t>(j));
      if (d < best)
        second = best, best = d, best_j = j;
      else if (d < second)
        second = d;
    }
    if (best_j < 0 || best > kDescriptorLow || best > 0.8 * second) continue;
    if (best < best_d2[best_j]) {
      best_d2[best_j] = best;
      best_for2[best_j] = static_cast<int>(i);
    }
  }
  std::vector<std::pair<int, int>> out;
  for (size_t j = 0; j < f2.size(); ++j) {
    if (best_for2[j] >= 0) {
      out.emplace_back(best_for2[j], static_cast<int>(j));
      angle_diff.push_back(f1.keypoints[best_for2[j]].angle - f2.keypoints[j].angle);
    }
  }
  std::vector<size_t> drop = RotationInconsistent(angle_diff);
  std::sort(drop.rbegin(), drop.rend());
  for (size_t k : drop) out.erase(out.begin() + static_cast<long>(k));
  return out;
}

int Fuse(const PinholeIntrinsics& K, const ScalePyramid& pyramid, Map* map, KeyFrame* kf,
         const std::vector<MapPointPtr>& points, double radius_px) {
  const Features& f = *kf->features;
  const Eigen::Vector3d centre = kf->Centre();
  int fused = 0;
  for (const MapPointPtr& p : points) {
    if (!p || p->bad || p->observations.count(kf)) continue;
    const Eigen::Vector3d pc = kf->T_cam_world * p->p_world;
    if (pc.z() <= 0) continue;
    const Eigen::Vector2d uv(K.fx * pc.x() / pc.z() + K.cx, K.fy * pc.y() / pc.z() + K.cy);
    if (uv.x() < 0 || uv.y() < 0 || uv.x() >= K.width || uv.y() >= K.height) continue;
    const Eigen::Vector3d po = p->p_world - centre;
    const double dist = po.norm();
    if (dist < 0.8 * p->min_distance || dist > 1.2 * p->max_distance) continue;
    if (po.dot(p->normal) < 0.5 * dist) continue;  // viewing angle over 60 degrees
    const int level = p->PredictLevel(dist, pyramid);
    const double r = radius_px * pyramid.Window(level);
    const uint8_t* d = p->descriptor.ptr<uint8_t>(0);
    int best = 256, best_i = -1;
    for (int i : f.InArea(uv.x(), uv.y(), r)) {
      const int kl = f.keypoints[i].octave;
      if (kl < level - 1 || kl > level) continue;
      const double e2 = (f.un[i] - uv).squaredNorm() * pyramid.inv_sigma2[kl];
      if (e2 > 5.99) continue;
      const int dd = DescriptorDistance(d, f.descriptors.ptr<uint8_t>(i));
      if (dd < best) best = dd, best_i = i;
    }
    if (best_i < 0 || best > kDescriptorLow) continue;
    MapPointPtr existing = kf->points[best_i];
    if (existing && !existing->bad) {
      if (existing->observations.size() > p->observations.size()) {
        map->Replace(p, existing);
      } else {
        map->Replace(existing, p);
      }
    } else {
      map->AddObservation(p, kf, best_i);
    }
    ++fused;
  }
  return fused;
}

}  // namespace egoexo::slam::internal
