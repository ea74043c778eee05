#include "map_types.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace egoexo::slam::internal {

ScalePyramid ScalePyramid::Make(int levels, double scale_factor, double noise_px) {
  ScalePyramid p;
  p.levels = levels;
  p.scale_factor = scale_factor;
  p.noise_px = noise_px;
  for (int i = 0; i < levels; ++i) {
    const double s = std::pow(scale_factor, i);
    p.scale.push_back(s);
    p.sigma2.push_back(s * s * noise_px * noise_px);
    p.inv_sigma2.push_back(1.0 / p.sigma2.back());
  }
  return p;
}

std::vector<int> Features::InArea(double u, double v, double radius_px, int min_level,
                                  int max_level) const {
  std::vector<int> out;
  if (grid_cols == 0) return out;
  const int c0 =
      std::max(0, static_cast<int>(std::floor((u - radius_px - grid_min_u) / grid_cell_px)));
  const int c1 = std::min(
      grid_cols - 1, static_cast<int>(std::floor((u + radius_px - grid_min_u) / grid_cell_px)));
  const int r0 =
      std::max(0, static_cast<int>(std::floor((v - radius_px - grid_min_v) / grid_cell_px)));
  const int r1 = std::min(
      grid_rows - 1, static_cast<int>(std::floor((v + radius_px - grid_min_v) / grid_cell_px)));
  if (c0 > c1 || r0 > r1) return out;
  const double r2 = radius_px * radius_px;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      for (int i : grid[r * grid_cols + c]) {
        const int level = keypoints[i].octave;
        if (min_level >= 0 && level < min_level) continue;
        if (max_level >= 0 && level > max_level) continue;
        if ((un[i] - Eigen::Vector2d(u, v)).squaredNorm() <= r2) out.push_back(i);
      }
    }
  }
  return out;
}

int MapPoint::PredictLevel(double distance, const ScalePyramid& pyramid) const {
  if (distance <= 0) return 0;
  const double ratio = max_distance / distance;
  int level = static_cast<int>(std::ceil(std::log(ratio) / std::log(pyramid.scale_factor)));
  return std::clamp(level, 0, pyramid.levels - 1);
}

int KeyFrame::TrackedPoints(int min_observations) const {
  int n = 0;
  for (const auto& p : points) {
    if (p && !p->bad && static_cast<int>(p->observations.size()) >= min_observations) ++n;
  }
  return n;
}

std::vector<KeyFrame*> KeyFrame::BestCovisible(size_t n, int min_weight) const {
  std::vector<std::pair<int, KeyFrame*>> v;
  for (const auto& [kf, w] : connections) {
    if (!kf->bad && w >= min_weight) v.emplace_back(w, kf);
  }
  std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second->id < b.second->id;
  });
  std::vector<KeyFrame*> out;
  for (size_t i = 0; i < v.size() && i < n; ++i) out.push_back(v[i].second);
  return out;
}

double KeyFrame::MedianDepth() const {
  std::vector<double> z;
  for (const auto& p : points) {
    if (p && !p->bad) z.push_back((T_cam_world * p->p_world).z());
  }
  if (z.empty()) return 1.0;
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  return z[z.size() / 2];
}

std::vector<KeyFrame*> Map::GoodKeyFrames() const {
  std::vector<KeyFrame*> out;
  for (const auto& kf : keyframes) {
    if (!kf->bad) out.push_back(kf.get());
  }
  return out;
}

KeyFrame* Map::AddKeyFrame(std::unique_ptr<KeyFrame> kf) {
  KeyFrame* raw = kf.get();
  keyframes.push_back(std::move(kf));
  ++good_keyframes;
  return raw;
}

void Map::AddObservation(const MapPointPtr& point, KeyFrame* kf, int index) {
  point->observations[kf] = index;
  kf->points[index] = point;
}

void Map::EraseObservation(const MapPointPtr& point, KeyFrame* kf) {
  auto it = point->observations.find(kf);
  if (it == point->observations.end()) return;
  if (kf->points[it->second] == point) kf->points[it->second] = nullptr;
  point->observations.erase(it);
  if (point->reference == kf && !point->observations.empty()) {
    point->reference = point->observations.begin()->first;
  }
  // A monocular point needs two views to be constrained.
  if (point->observations.size() <= 1) SetBad(point);
}

void Map::SetBad(const MapPointPtr& point) {
  if (point->bad) return;
  point->bad = true;
  MapPointPtr keep = point;  // the erase below may drop the last owning reference
  for (auto& [kf, index] : keep->observations) {
    if (kf->points[index] == keep) kf->points[index] = nullptr;
  }
  keep->observations.clear();
  points.erase(keep);
}

void Map::Replace(const MapPointPtr& from, const MapPointPtr& into) {
  if (from == into || from->bad) return;
  MapPointPtr keep = from;
  for (auto& [kf, index] : keep->observations) {
    if (into->observations.count(kf) == 0) {
      kf->points[index] = into;
      into->observations[kf] = index;
    } else if (kf->points[index] == keep) {
      kf->points[index] = nullptr;
    }
  }
  into->visible += keep->visible;
  into->found += keep->found;
  keep->observations.clear();
  keep->bad = true;
  points.erase(keep);
}

void Map::UpdateConnections(KeyFrame* kf) {
  KeyFrameWeights counts;
  for (const auto& p : kf->points) {
    if (!p || p->bad) continue;
    for (const auto& [other, index] : p->observations) {
      (void)index;
      if (other != kf) ++counts[other];
    }
  }
  // Drop old links both ways, then link with weight >= 15 (ORB-SLAM), or at least the best one.
  for (auto& [other, w] : kf->connections) {
    (void)w;
    other->connections.erase(kf);
  }
  kf->connections.clear();
  KeyFrame* best = nullptr;
  int best_w = 0;
  for (const auto& [other, w] : counts) {
    if (other->bad) continue;
    if (w > best_w) best_w = w, best = other;
    if (w >= 15) {
      kf->connections[other] = w;
      other->connections[kf] = w;
    }
  }
  if (kf->connections.empty() && best) {
    kf->connections[best] = best_w;
    best->connections[kf] = best_w;
  }
}

void Map::UpdatePointStatistics(MapPoint* point, const ScalePyramid& pyramid) {
  if (point->bad || point->observations.empty()) return;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  std::vector<const uint8_t*> descs;
  for (const auto& [kf, index] : point->observations) {
    const Eigen::Vector3d dir = point->p_world - kf->Centre();
    normal += dir.normalized();
    descs.push_back(kf->features->descriptors.ptr<uint8_t>(index));
  }
  point->normal = normal.normalized();
  // Distance range from the reference keyframe's observation (ORB-SLAM's UpdateNormalAndDepth).
  KeyFrame* ref = point->reference;
  if (!ref || point->observations.count(ref) == 0) ref = point->observations.begin()->first;
  const int level = ref->features->keypoints[point->observations.at(ref)].octave;
  const double dist = (point->p_world - ref->Centre()).norm();
  point->max_distance = dist * pyramid.scale[level];
  point->min_distance = point->max_distance / pyramid.scale[pyramid.levels - 1];
  // Distinctive descriptor: the one with the least median distance to the others.
  const size_t n = descs.size();
  if (n == 1) {
    point->descriptor = ref->features->descriptors.row(point->observations.at(ref)).clone();
    return;
  }
  size_t best = 0;
  int best_median = 1 << 30;
  std::vector<int> d(n);
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) d[j] = i == j ? 0 : DescriptorDistance(descs[i], descs[j]);
    std::nth_element(d.begin(), d.begin() + (n - 1) / 2, d.end());
    if (d[(n - 1) / 2] < best_median) best_median = d[(n - 1) / 2], best = i;
  }
  point->descriptor = cv::Mat(1, 32, CV_8U, const_cast<uint8_t*>(descs[best])).clone();
}

Isometry3 KeyFrame::CurrentPose() const {
  Isometry3 T_cam_x = Isometry3::Identity();
  const KeyFrame* k = this;
  while (k->bad && k->parent) {  // parents are chosen among good keyframes: no cycles
    T_cam_x = T_cam_x * k->T_cam_parent;
    k = k->parent;
  }
  return T_cam_x * k->T_cam_world;
}

void Map::SetKeyFrameBad(KeyFrame* kf) {
  if (kf->bad || kf == first) return;
  KeyFrame* parent = nullptr;
  int best = 0;
  for (const auto& [other, w] : kf->connections) {
    if (!other->bad && (w > best || (w == best && parent && other->id < parent->id))) {
      parent = other;
      best = w;
    }
  }
  if (!parent && first && !first->bad) parent = first;
  if (parent) {
    kf->parent = parent;
    kf->T_cam_parent = kf->T_cam_world * parent->T_cam_world.inverse();
  }
  for (auto& [other, w] : kf->connections) {
    (void)w;
    other->connections.erase(kf);
  }
  kf->connections.clear();
  for (size_t i = 0; i < kf->points.size(); ++i) {
    if (MapPointPtr p = kf->points[i]) EraseObservation(p, kf);
  }
  kf->bad = true;
  --good_keyframes;
  // Keep the pose (frames were tracked relative to it) but release the features.
  kf->points.clear();
  kf->thumbnail.release();
}

bool DebugLog() {
  static const bool enabled = std::getenv("EGOEXO_SLAM_DEBUG") != nullptr;
  return enabled;
}

int DescriptorDistance(const uint8_t* a, const uint8_t* b) {
  const uint64_t* pa = reinterpret_cast<const uint64_t*>(a);
  const uint64_t* pb = reinterpret_cast<const uint64_t*>(b);
  int d = 0;
  for (int i = 0; i < 4; ++i) d += __builtin_popcountll(pa[i] ^ pb[i]);
  return d;
}

}  // namespace egoexo::slam::internal
