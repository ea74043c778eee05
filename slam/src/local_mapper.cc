#include "local_mapper.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>

#include "bundle_adjustment.h"
#include "geometry.h"
#include "matcher.h"

namespace egoexo::slam::internal {

LocalMapper::LocalMapper(const PinholeIntrinsics& K, const ScalePyramid& pyramid,
                         const SlamOptions& options)
    : K_(K), pyramid_(pyramid), options_(options) {
  thread_ = std::thread([this] { Run(); });
}

LocalMapper::~LocalMapper() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    abort_ba_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void LocalMapper::Push(std::shared_ptr<Map> map, KeyFrame* kf) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.push_back({std::move(map), kf});
  }
  cv_.notify_one();
}

bool LocalMapper::Idle() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queue_.empty() && !busy_;
}

size_t LocalMapper::QueueSize() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queue_.size();
}

void LocalMapper::WaitIdle() {
  std::unique_lock<std::mutex> lock(mutex_);
  idle_cv_.wait(lock, [&] { return IdleOrStopped(); });
}

bool LocalMapper::WaitIdleFor(double timeout_s) {
  std::unique_lock<std::mutex> lock(mutex_);
  return idle_cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                           [&] { return IdleOrStopped(); });
}

void LocalMapper::Run() {
  for (;;) {
    Item item;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      item = queue_.front();
      queue_.pop_front();
      busy_ = true;
      abort_ba_ = false;
    }
    Process(item);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      busy_ = false;
    }
    idle_cv_.notify_all();
  }
}

void LocalMapper::PublishSnapshot(const Map& map) {
  auto snap = std::make_shared<MapSnapshot>();
  std::lock_guard<std::mutex> lock(map.mutex);
  snap->map_id = map.map_id;
  for (const auto& kf : map.keyframes) {
    if (kf->bad) continue;
    KeyFrameInfo info;
    info.id = kf->id;
    info.frame_index = kf->frame_id;
    info.t_s = kf->t_s;
    info.T_world_cam = kf->T_cam_world.inverse();
    for (const auto& p : kf->points) {
      if (p && !p->bad) info.point_ids.push_back(p->id);
    }
    snap->keyframes.push_back(std::move(info));
  }
  snap->points.reserve(map.points.size());
  for (const auto& p : map.points) {
    if (p->bad) continue;
    MapPointInfo info;
    info.id = p->id;
    info.p_world = p->p_world;
    info.colour_rgb = Eigen::Vector3f(p->colour_bgr[2], p->colour_bgr[1], p->colour_bgr[0]) / 255.f;
    info.observations = static_cast<int>(p->observations.size());
    snap->points.push_back(info);
  }
  std::sort(snap->points.begin(), snap->points.end(),
            [](const MapPointInfo& a, const MapPointInfo& b) { return a.id < b.id; });
  snapshot_.Publish(std::move(snap));
}

void LocalMapper::Process(const Item& item) {
  Map* map = item.map.get();
  KeyFrame* kf = item.kf;
  if (recent_map_ != map) {
    recent_points_.clear();
    recent_map_ = map;
  }
  const bool debug = DebugLog();
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto ms_since = [](Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
  };
  ProcessNewKeyFrame(map, kf);
  const size_t points0 = map->points.size();
  CullRecentPoints(map, kf);
  const size_t points1 = map->points.size();
  const auto t_tri = Clock::now();
  CreateNewPoints(map, kf);
  const double tri_ms = ms_since(t_tri);
  const size_t points2 = map->points.size();
  const auto t_fuse = Clock::now();
  if (QueueSize() == 0) SearchInNeighbours(map, kf);
  const double fuse_ms = ms_since(t_fuse);
  const size_t points3 = map->points.size();
  const auto t_ba = Clock::now();
  BundleAdjustmentReport report;
  bool ba_ran = false;
  if (QueueSize() == 0 && !abort_ba_) {
    ba_ran = true;
    std::vector<KeyFrame*> local;
    {
      std::lock_guard<std::mutex> lock(map->mutex);  // tracking updates covisibility
      local = kf->BestCovisible(options_.local_ba_keyframes - 1);
    }
    local.insert(local.begin(), kf);
    BundleAdjustmentOptions ba;
    ba.iterations = options_.local_ba_iterations;
    report = BundleAdjust(K_, pyramid_, map, local, ba, &abort_ba_);
    ++ba_runs_;
    CullKeyFrames(map, kf);
  }
  const double ba_ms = ms_since(t_ba);
  if (debug) {
    std::fprintf(stderr,
                 "[mapping-time] total %.1f ms: triangulation %.1f, fusion %.1f, BA+culling %.1f\n",
                 ms_since(t0), tri_ms, fuse_ms, ba_ms);
    std::fprintf(stderr,
                 "[mapping] kf %lu (frame %lu): tracked %d, points %zu, culled %zd, new %zd, "
                 "fused -%zd, BA kfs %d+%d fixed, pts %d, rms %.2f->%.2f px, outliers %d, "
                 "neighbours %zu%s\n",
                 (unsigned long)kf->id, (unsigned long)kf->frame_id, kf->TrackedPoints(1),
                 map->points.size(), points0 - points1, points2 - points1, points2 - points3,
                 report.keyframes, report.fixed_keyframes, report.points, report.initial_rms_px,
                 report.final_rms_px, report.removed_observations, kf->connections.size(),
                 report.aborted ? ", aborted" : (ba_ran ? "" : ", no BA"));
  }
  PublishSnapshot(*map);
}

void LocalMapper::ProcessNewKeyFrame(Map* map, KeyFrame* kf) {
  std::lock_guard<std::mutex> lock(map->mutex);
  for (size_t i = 0; i < kf->points.size(); ++i) {
    const MapPointPtr p = kf->points[i];
    if (!p) continue;
    if (p->bad) {
      kf->points[i] = nullptr;
      continue;
    }
    if (p->observations.count(kf)) {
      continue;  // made with this keyframe (initialisation)
    }
    // The point may already be seen at another keypoint of this keyframe: keep the first.
    map->AddObservation(p, kf, static_cast<int>(i));
    map->UpdatePointStatistics(p.get(), pyramid_);
  }
  map->UpdateConnections(kf);
}

void LocalMapper::CullRecentPoints(Map* map, KeyFrame* kf) {
  std::lock_guard<std::mutex> lock(map->mutex);
  std::vector<MapPointPtr> keep;
  for (const MapPointPtr& p : recent_points_) {
    if (p->bad) continue;
    const uint64_t age = kf->id - p->first_keyframe_id;
    if (p->FoundRatio() < 0.25) {
      map->SetBad(p);  // tracking rarely finds it where it should be seen
    } else if (age >= 2 && p->observations.size() <= 2) {
      map->SetBad(p);  // not confirmed by a third keyframe
    } else if (age < 3) {
      keep.push_back(p);
    }
  }
  recent_points_ = std::move(keep);
}

void LocalMapper::CreateNewPoints(Map* map, KeyFrame* kf) {
  std::vector<KeyFrame*> neighbours = kf->BestCovisible(options_.triangulation_neighbours);
  if (kf->pose_given) {
    // The keyframes just before it in time too: with given poses a new map starts without
    // points, so covisibility cannot find its first partners (nor one after a turn).
    std::lock_guard<std::mutex> lock(map->mutex);
    // Keyframes are kept in the order they were made: those before `kf`, not those that tracking
    // has made since (still queued here when mapping lags).
    auto it = std::find_if(map->keyframes.rbegin(), map->keyframes.rend(),
                           [kf](const std::unique_ptr<KeyFrame>& k) { return k.get() == kf; });
    int added = 0;
    for (; it != map->keyframes.rend() && added < options_.triangulation_neighbours; ++it) {
      KeyFrame* other = it->get();
      if (other == kf || other->bad) continue;
      if (std::find(neighbours.begin(), neighbours.end(), other) == neighbours.end())
        neighbours.push_back(other);
      ++added;
    }
  }
  const Features& f1 = *kf->features;
  const Eigen::Vector3d O1 = kf->Centre();
  const Isometry3 T1 = kf->T_cam_world;
  const double ratio_factor = 1.5 * pyramid_.scale_factor;
  for (KeyFrame* kf2 : neighbours) {
    if (kf2->bad) continue;
    const Eigen::Vector3d O2 = kf2->Centre();
    const double baseline = (O2 - O1).norm();
    if (baseline / kf2->MedianDepth() < 0.01) continue;  // too little parallax to triangulate
    std::vector<bool> free1(f1.size()), free2(kf2->features->size());
    for (size_t i = 0; i < free1.size(); ++i) free1[i] = !kf->points[i];
    for (size_t i = 0; i < free2.size(); ++i) free2[i] = !kf2->points[i];
    const auto matches = SearchForTriangulation(K_, pyramid_, *kf, *kf2, free1, free2);
    const Features& f2 = *kf2->features;
    const Isometry3 T2 = kf2->T_cam_world;
    std::vector<std::tuple<int, int, Eigen::Vector3d>> made;
    for (const auto& [i1, i2] : matches) {
      const Eigen::Vector2d& u1 = f1.un[i1];
      const Eigen::Vector2d& u2 = f2.un[i2];
      const Eigen::Vector3d ray1 = T1.linear().transpose() * K_.Unproject(u1);
      const Eigen::Vector3d ray2 = T2.linear().transpose() * K_.Unproject(u2);
      const double cos_rays = ray1.dot(ray2) / (ray1.norm() * ray2.norm());
      if (!(cos_rays > 0 && cos_rays < 0.9998)) continue;
      const auto p = Triangulate(K_, T1, T2, u1, u2);
      if (!p) continue;
      const Eigen::Vector3d p1 = T1 * *p, p2 = T2 * *p;
      if (p1.z() <= 0 || p2.z() <= 0) continue;
      const int l1 = f1.keypoints[i1].octave, l2 = f2.keypoints[i2].octave;
      if ((K_.Project(p1) - u1).squaredNorm() > 5.991 * pyramid_.sigma2[l1]) continue;
      if ((K_.Project(p2) - u2).squaredNorm() > 5.991 * pyramid_.sigma2[l2]) continue;
      // Scale consistency: the distance ratio must agree with the pyramid levels' ratio.
      const double d1 = (*p - O1).norm(), d2 = (*p - O2).norm();
      if (d1 <= 0 || d2 <= 0) continue;
      const double ratio_dist = d2 / d1;
      const double ratio_octave = pyramid_.scale[l1] / pyramid_.scale[l2];
      if (ratio_dist * ratio_factor < ratio_octave || ratio_dist > ratio_octave * ratio_factor)
        continue;
      made.emplace_back(i1, i2, *p);
    }
    std::lock_guard<std::mutex> lock(map->mutex);
    for (const auto& [i1, i2, p_world] : made) {
      if (kf->points[i1] || kf2->points[i2] || kf2->bad) continue;
      auto point = std::make_shared<MapPoint>();
      point->id = map->next_point_id++;
      point->p_world = p_world;
      point->reference = kf;
      point->first_keyframe_id = kf->id;
      point->colour_bgr = f1.colours_bgr[i1];
      map->points.insert(point);
      map->AddObservation(point, kf, i1);
      map->AddObservation(point, kf2, i2);
      map->UpdatePointStatistics(point.get(), pyramid_);
      recent_points_.push_back(point);
    }
  }
  std::lock_guard<std::mutex> lock(map->mutex);
  map->UpdateConnections(kf);
}

void LocalMapper::SearchInNeighbours(Map* map, KeyFrame* kf) {
  std::vector<KeyFrame*> targets;
  std::set<KeyFrame*> seen{kf};
  for (KeyFrame* n : kf->BestCovisible(20)) {
    if (!seen.insert(n).second) continue;
    targets.push_back(n);
    for (KeyFrame* n2 : n->BestCovisible(5)) {
      if (seen.insert(n2).second) targets.push_back(n2);
    }
  }
  std::lock_guard<std::mutex> lock(map->mutex);
  std::vector<MapPointPtr> own;
  for (const auto& p : kf->points) {
    if (p && !p->bad) own.push_back(p);
  }
  for (KeyFrame* t : targets) Fuse(K_, pyramid_, map, t, own, 3.0);
  std::vector<MapPointPtr> theirs;
  std::set<MapPoint*> unique;
  for (KeyFrame* t : targets) {
    for (const auto& p : t->points) {
      if (p && !p->bad && unique.insert(p.get()).second) theirs.push_back(p);
    }
  }
  Fuse(K_, pyramid_, map, kf, theirs, 3.0);
  for (const auto& p : kf->points) {
    if (p && !p->bad) map->UpdatePointStatistics(p.get(), pyramid_);
  }
  map->UpdateConnections(kf);
  for (KeyFrame* t : targets) map->UpdateConnections(t);
}

void LocalMapper::CullKeyFrames(Map* map, KeyFrame* kf) {
  std::lock_guard<std::mutex> lock(map->mutex);
  for (KeyFrame* other : kf->BestCovisible(1000)) {
    if (other->bad || other->fixed || other == kf) continue;
    int total = 0, redundant = 0;
    for (size_t i = 0; i < other->points.size(); ++i) {
      const MapPointPtr& p = other->points[i];
      if (!p || p->bad) continue;
      ++total;
      if (p->observations.size() <= 3) continue;
      const int level = other->features->keypoints[i].octave;
      int seen_by = 0;
      for (const auto& [kf2, index] : p->observations) {
        if (kf2 == other) continue;
        if (kf2->features->keypoints[index].octave <= level + 1 && ++seen_by >= 3) break;
      }
      if (seen_by >= 3) ++redundant;
    }
    if (total > 0 && redundant > options_.keyframe_redundancy * total) {
      map->SetKeyFrameBad(other);
      ++culled_;
    }
  }
}

}  // namespace egoexo::slam::internal
