#include "egoexo/ground/ground_fusion.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <numeric>
#include <unordered_set>

namespace egoexo::ground {
namespace {

constexpr size_t kMaxShownPoints = 4000;  // drawn map points (8 triangles each)
constexpr size_t kShownKeyframes = 8;     // the latest keyframes' points are drawn

// Small self-lit octahedra at `points` (world), ground points green, the others red.
std::shared_ptr<const Mesh> PointsMesh(
    const std::vector<std::vector<std::pair<Eigen::Vector3f, bool>>>& keyframes, float radius) {
  size_t total = 0;
  for (const auto& k : keyframes) total += k.size();
  if (total == 0) return nullptr;
  const size_t stride = (total + kMaxShownPoints - 1) / kMaxShownPoints;
  auto mesh = std::make_shared<Mesh>();
  Material ground, other;
  ground.albedo = {0.35f, 0.95f, 0.45f};
  other.albedo = {0.95f, 0.35f, 0.3f};
  ground.emission = other.emission = 0.8f;
  mesh->materials = {ground, other};
  const Eigen::Vector3f axes[6] = {Eigen::Vector3f::UnitX(), -Eigen::Vector3f::UnitX(),
                                   Eigen::Vector3f::UnitY(), -Eigen::Vector3f::UnitY(),
                                   Eigen::Vector3f::UnitZ(), -Eigen::Vector3f::UnitZ()};
  // Faces as (x-sign, y-sign, z-sign) corners: +x,+y,+z ... counter-clockwise from outside.
  const int faces[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                           {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  size_t index = 0;
  for (const auto& k : keyframes) {
    for (const auto& [p, is_ground] : k) {
      if (index++ % stride != 0) continue;
      const int base = static_cast<int>(mesh->positions.size());
      for (const Eigen::Vector3f& a : axes) mesh->positions.push_back(p + radius * a);
      for (const auto& f : faces) {
        mesh->triangles.emplace_back(base + f[0], base + f[1], base + f[2]);
        mesh->material_ids.push_back(is_ground ? 0 : 1);
      }
    }
  }
  return mesh;
}

}  // namespace

GroundFusion::GroundFusion(const GroundOptions& options, ProjectFn project, ImageSize image)
    : options_((options.Check(), options)),
      project_(std::move(project)),
      image_(image),
      map_(options.fusion),
      snapshot_(std::make_shared<GroundSnapshot>()) {}

double GroundFusion::AltitudeAt(const Eigen::Vector3d& camera_world) const {
  if (map_.has_frame()) {
    const Eigen::Vector3d c_g = map_.T_world_ground().inverse() * camera_world;
    if (const auto z = map_.HeightAt(c_g.x(), c_g.y())) return c_g.z() - *z;
  }
  if (last_success_index_ < 0) return NAN;
  return history_[last_success_index_].plane.SignedDistance(camera_world);
}

FrameMetrics GroundFusion::Process(const GroundInput& input) {
  const auto start = std::chrono::steady_clock::now();
  FrameMetrics m;
  m.frame_index = input.frame_index;
  m.t_s = input.t_s;
  m.points = static_cast<int>(input.points.size());
  m.map_id = input.map_id;
  if (have_map_id_ && input.map_id != map_id_) {
    // Another SLAM map: another world frame. Nothing fused so far applies to it.
    map_ = GroundMap(options_.fusion);
    have_up_ = false;
    last_success_index_ = -1;
    recent_points_.clear();
    auto cleared = std::make_shared<GroundSnapshot>(*snapshot_);
    cleared->tiles.clear();
    cleared->triangles = 0;
    snapshot_ = std::move(cleared);
    m.new_map = true;
  }
  have_map_id_ = true;
  map_id_ = input.map_id;
  const Isometry3& T_world_cam = input.T_world_cam;
  const Isometry3 T_cam_world = T_world_cam.inverse();
  const Eigen::Vector3d c = T_world_cam.translation();
  // Before any plane, world up is the first keyframe's camera -y (docs/ARCHITECTURE.md).
  if (!have_up_) {
    up_world_ = CameraUpWorld(T_world_cam);
    have_up_ = true;
  }

  // (i) Candidates: seen by enough keyframes, in front, inside the image, and on the ground side
  // of the orientation-adjusted horizon.
  std::vector<Eigen::Vector3d> candidates;
  std::vector<uint64_t> candidate_ids;
  for (const GroundPoint& p : input.points) {
    if (p.observations < options_.candidates.min_observations) continue;
    const Eigen::Vector3d p_cam = T_cam_world * p.p_world;
    if (p_cam.z() < options_.candidates.min_depth_u) continue;
    if (!image_.Contains(project_(p_cam))) continue;
    if (ElevationDeg(T_world_cam, up_world_, p.p_world) >= -options_.candidates.horizon_margin_deg)
      continue;
    candidates.push_back(p.p_world);
    candidate_ids.push_back(p.id);
  }
  m.candidates = static_cast<int>(candidates.size());

  // (ii) The plane, with the camera's up as the normal prior.
  PlaneOptions plane_options = options_.plane;
  plane_options.seed = options_.plane.seed + input.frame_index;
  const std::optional<PlaneFit> fit =
      FitGroundPlane(candidates, CameraUpWorld(T_world_cam), plane_options);
  std::vector<Eigen::Vector3d> ground;
  if (fit) {
    const Plane& plane = fit->plane;
    m.plane = plane;
    m.inliers = static_cast<int>(fit->inliers.size());
    m.inlier_fraction = fit->inlier_fraction;
    m.rmse_u = fit->rmse_u;
    m.altitude_u = plane.SignedDistance(c);
    // Labels: within the band and below the camera (along the plane normal).
    for (size_t i = 0; i < candidates.size(); ++i) {
      const double dist = plane.SignedDistance(candidates[i]);
      if (std::abs(dist) < options_.plane.ground_band_u && plane.n.dot(candidates[i] - c) < 0) {
        ground.push_back(candidates[i]);
        m.ground_ids.push_back(candidate_ids[i]);
      }
    }
    m.ground_points = static_cast<int>(ground.size());
    // A plane the camera is not above is no ground to draw (a ceiling seen from below).
    m.success = m.altitude_u > 0;
    if (m.success && last_success_index_ >= 0) {
      const FrameMetrics& prev = history_[last_success_index_];
      m.normal_drift_deg = AngleDeg(plane.n, prev.plane.n);
      m.altitude_drift_u = std::abs(m.altitude_u - prev.altitude_u);
    }
  }

  // (iii, iv) The patch, fused into the tiles.
  std::vector<TileKey> changed;
  if (m.success) {
    if (!map_.has_frame()) {
      // The ground frame: z along the first plane's normal, origin under the camera, x along
      // the camera's forward direction on the plane.
      Eigen::Vector3d x = T_world_cam.linear().col(2);
      x -= x.dot(m.plane.n) * m.plane.n;
      if (x.norm() < 1e-6) x = m.plane.n.unitOrthogonal();
      x.normalize();
      Isometry3 T_world_ground = Isometry3::Identity();
      T_world_ground.linear().col(0) = x;
      T_world_ground.linear().col(1) = m.plane.n.cross(x);
      T_world_ground.linear().col(2) = m.plane.n;
      T_world_ground.translation() = c - m.plane.SignedDistance(c) * m.plane.n;
      map_.SetFrame(T_world_ground);
      up_world_ = m.plane.n;
    }
    if (const auto patch =
            BuildPatch(m.plane, T_world_cam, ground, project_, image_, options_.patch)) {
      m.patch_triangles = static_cast<int>(patch->triangles.size());
      const IntegrateStats s = map_.Integrate(*patch, input.image_bgr, T_world_cam, project_);
      m.cells_updated = s.cells_updated;
      changed = map_.TakeChangedTiles();
    }
  }
  m.tiles_changed = static_cast<int>(changed.size());
  m.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

  history_.push_back(m);
  history_.back().ground_ids.clear();  // the caller gets them; the history keeps numbers only
  history_.back().ground_ids.shrink_to_fit();
  if (m.success) last_success_index_ = static_cast<int>(history_.size()) - 1;

  // A new snapshot: unchanged tiles shared, changed ones rebuilt.
  auto next = std::make_shared<GroundSnapshot>(*snapshot_);
  ++next->version;  // tiles, metrics or points changed
  next->T_world_ground = map_.T_world_ground();
  // The triangle count follows the replaced tiles (not a sum over the whole map per keyframe).
  for (const TileKey& key : changed) {
    std::shared_ptr<const Mesh> mesh = map_.BuildTileMesh(key);
    if (const auto old = next->tiles.find(key.Packed()); old != next->tiles.end())
      next->triangles -= old->second.mesh->num_triangles();
    if (mesh) {
      next->triangles += mesh->num_triangles();
      next->tiles[key.Packed()] = GroundTileMesh{++revision_, std::move(mesh)};
    } else {
      next->tiles.erase(key.Packed());
    }
  }

  // The points this keyframe saw, for the orbit view's optional map points.
  {
    std::unordered_set<uint64_t> is_ground(m.ground_ids.begin(), m.ground_ids.end());
    std::vector<std::pair<Eigen::Vector3f, bool>> seen;
    seen.reserve(input.points.size());
    for (const GroundPoint& p : input.points)
      seen.emplace_back(p.p_world.cast<float>(), is_ground.count(p.id) > 0);
    recent_points_.push_back(std::move(seen));
    if (recent_points_.size() > kShownKeyframes) recent_points_.erase(recent_points_.begin());
    // A point's size follows the scene's scale: 1.2 % of the altitude (metres or SLAM units) of
    // the latest successful plane (a failed one may lie above the camera).
    const double altitude =
        last_success_index_ >= 0 ? history_[last_success_index_].altitude_u : 1.0;
    next->points_mesh = PointsMesh(recent_points_, static_cast<float>(0.012 * altitude));
    next->points = 0;
    for (const auto& k : recent_points_) next->points += k.size();
  }
  next->memory_bytes = map_.memory_bytes();
  // The time includes the tile rebuilds: what the ground thread spends per keyframe.
  m.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  history_.back().ms = m.ms;
  next->last = history_.back();
  next->summary = Summarize(history_);
  snapshot_ = std::move(next);
  return m;
}

MetricsSummary Summarize(const std::vector<FrameMetrics>& frames) {
  MetricsSummary s;
  s.frames = static_cast<int>(frames.size());
  if (frames.empty()) return s;
  const auto mean_of = [&](auto field) {
    double sum = 0;
    int n = 0;
    for (const FrameMetrics& f : frames) {
      const double v = field(f);
      if (f.success && std::isfinite(v)) {
        sum += v;
        ++n;
      }
    }
    return n > 0 ? sum / n : NAN;
  };
  int ok = 0;
  for (const FrameMetrics& f : frames) ok += f.success;
  s.success_rate = static_cast<double>(ok) / frames.size();
  s.inlier_fraction = mean_of([](const FrameMetrics& f) { return f.inlier_fraction; });
  s.rmse_u = mean_of([](const FrameMetrics& f) { return f.rmse_u; });
  s.normal_drift_deg = mean_of([](const FrameMetrics& f) { return f.normal_drift_deg; });
  s.altitude_drift_u = mean_of([](const FrameMetrics& f) { return f.altitude_drift_u; });
  const double mean_alt = mean_of([](const FrameMetrics& f) { return f.altitude_u; });
  s.altitude_std_u = std::sqrt(mean_of([&](const FrameMetrics& f) {
    return (f.altitude_u - mean_alt) * (f.altitude_u - mean_alt);
  }));
  std::vector<double> ms;
  for (const FrameMetrics& f : frames) ms.push_back(f.ms);
  std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
  s.median_ms = ms[ms.size() / 2];
  return s;
}

std::string MetricsCsvHeader() {
  return "frame,t_s,map_id,points,candidates,success,inliers,inlier_fraction,rmse_u,normal_drift_"
         "deg,"
         "altitude_u,altitude_drift_u,ground_points,patch_triangles,cells_updated,tiles_changed,"
         "ms,n_x,n_y,n_z,d\n";
}

std::string MetricsCsvRow(const FrameMetrics& m) {
  char line[512];
  std::snprintf(
      line, sizeof(line),
      "%llu,%.6f,%u,%d,%d,%d,%d,%.6f,%.6f,%.4f,%.6f,%.6f,%d,%d,%d,%d,%.3f,%.6f,%.6f,%.6f,%.6f\n",
      static_cast<unsigned long long>(m.frame_index), m.t_s, m.map_id, m.points, m.candidates,
      m.success ? 1 : 0, m.inliers, m.inlier_fraction, m.rmse_u, m.normal_drift_deg, m.altitude_u,
      m.altitude_drift_u, m.ground_points, m.patch_triangles, m.cells_updated, m.tiles_changed,
      m.ms, m.plane.n.x(), m.plane.n.y(), m.plane.n.z(), m.plane.d);
  return line;
}

}  // namespace egoexo::ground
