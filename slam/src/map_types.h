// The SLAM map's building blocks (internal to slam/): frames, keyframes, map points, the map.
//
// Poses are stored as T_cam_world (R_cw, t_cw: p_cam = R_cw p_world + t_cw) because every hot loop
// projects world points into a camera. Keypoint positions `un` are undistorted pixels of the
// calibration's pinhole K (the lens model is removed once, at extraction), so every reprojection
// error below is in pixels of K.
//
// Threading: a Map and everything reachable from it is guarded by Map::mutex, except a
// keyframe's features (keypoints, descriptors, colours), which are immutable once built.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <set>
#include <unordered_set>
#include <vector>

#include "egoexo/common/camera.h"
#include "egoexo/common/transform.h"

namespace egoexo::slam::internal {

struct KeyFrame;

// Keyframes ordered by id, not by address: iteration order must not depend on the heap, or
// results differ from run to run.
struct KeyFrameOrder {
  bool operator()(const KeyFrame* a, const KeyFrame* b) const;
};
using KeyFrameWeights = std::map<KeyFrame*, int, KeyFrameOrder>;

// Scale pyramid of the ORB extractor: level i is the image shrunk by scale_factor^i.
struct ScalePyramid {
  int levels = 8;
  double scale_factor = 1.2;
  std::vector<double> scale;  // scale_factor^i
  // Keypoint position noise at level 0 (px) and the window scale: 1 at 640 px of image width,
  // where ORB-SLAM's thresholds were tuned, growing with the width (a calibration's residual
  // error and the image motion in pixels grow with the resolution too).
  double noise_px = 1.0;
  std::vector<double> sigma2;  // (noise_px scale)²: variance of a keypoint's position (px²)
  std::vector<double> inv_sigma2;
  double Window(int level) const { return scale[level] * noise_px; }  // px per unit of radius
  static ScalePyramid Make(int levels, double scale_factor, double noise_px = 1.0);
};

// Features of one image, in a grid of cells for windowed search.
struct Features {
  std::vector<cv::KeyPoint> keypoints;  // distorted pixels, octave = pyramid level
  std::vector<Eigen::Vector2d> un;      // undistorted pixels (K), same order
  cv::Mat descriptors;                  // N x 32, CV_8U (ORB)
  std::vector<cv::Vec3b> colours_bgr;   // image colour at each keypoint
  bool equalised = false;               // taken from the contrast-equalised image
  // Grid over the undistorted image bounds: cell (cx, cy) holds keypoint indices.
  double grid_min_u = 0, grid_min_v = 0, grid_cell_px = 1;
  int grid_cols = 0, grid_rows = 0;
  std::vector<std::vector<int>> grid;
  size_t size() const { return keypoints.size(); }
  // Indices of keypoints within `radius_px` of (u, v) with octave in [min_level, max_level].
  std::vector<int> InArea(double u, double v, double radius_px, int min_level = -1,
                          int max_level = -1) const;
};

struct MapPoint {
  uint64_t id = 0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  cv::Mat descriptor;  // the most distinctive of its observations' descriptors
  cv::Vec3b colour_bgr{0, 0, 0};
  KeyFrameWeights observations;                       // keyframe -> keypoint index
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // mean viewing direction (unit)
  double min_distance = 0, max_distance = 0;          // scale-invariance range, world units
  KeyFrame* reference = nullptr;                      // keyframe it was created in
  uint64_t first_keyframe_id = 0;
  int visible = 1, found = 1;  // tracking counters for the found-ratio culling test
  // The frame whose local-map search last took this point (tracking thread, under the lock):
  // marks it matched or queued without a per-frame set.
  uint64_t local_map_frame = UINT64_MAX;
  bool bad = false;
  double FoundRatio() const { return static_cast<double>(found) / visible; }
  int PredictLevel(double distance, const ScalePyramid& pyramid) const;
};
using MapPointPtr = std::shared_ptr<MapPoint>;

// A frame being tracked.
struct Frame {
  uint64_t id = 0;
  double t_s = 0;
  std::shared_ptr<const Features> features;
  std::vector<MapPointPtr> points;  // per keypoint, nullptr when unmatched
  std::vector<bool> outlier;
  Isometry3 T_cam_world = Isometry3::Identity();
  cv::Mat gray;          // the image (8-bit grey): thumbnails are made from it when needed
  cv::Mat feature_gray;  // the grey image its features came from (equalised when dim)
  Eigen::Vector3d Centre() const { return T_cam_world.inverse().translation(); }
  void Reset(size_t n) {
    points.assign(n, nullptr);
    outlier.assign(n, false);
  }
};

struct KeyFrame {
  uint64_t id = 0;
  uint64_t frame_id = 0;
  double t_s = 0;
  std::shared_ptr<const Features> features;
  std::vector<MapPointPtr> points;  // per keypoint
  Isometry3 T_cam_world = Isometry3::Identity();
  KeyFrameWeights connections;  // covisibility weights (shared points)
  cv::Mat thumbnail;            // small blurred grey image for relocalisation
  bool bad = false;
  bool fixed = false;  // the gauge: the map's first keyframe (every keyframe when pose_given)
  // Its pose came from outside (SlamSystem::TrackWithPose): fixed, and triangulated with the
  // keyframes just before it as well as its covisible ones (a new map has no covisibility yet).
  bool pose_given = false;
  // Set when culled (ORB-SLAM's spanning-tree parent): its best covisible keyframe then and the
  // pose relative to it, so that frames tracked against this keyframe follow what the bundle
  // adjustment later does to the map (this keyframe's own pose is no longer optimised).
  KeyFrame* parent = nullptr;
  Isometry3 T_cam_parent = Isometry3::Identity();

  Eigen::Vector3d Centre() const { return T_cam_world.inverse().translation(); }
  // T_cam_world as the map has it now: through the parents of culled keyframes. Under the lock.
  Isometry3 CurrentPose() const;
  int TrackedPoints(int min_observations) const;
  std::vector<KeyFrame*> BestCovisible(size_t n, int min_weight = 0) const;
  double MedianDepth() const;
};

inline bool KeyFrameOrder::operator()(const KeyFrame* a, const KeyFrame* b) const {
  return a->id < b->id;
}

struct Map {
  mutable std::mutex mutex;
  uint32_t map_id = 0;
  std::vector<std::unique_ptr<KeyFrame>> keyframes;  // all ever made (bad ones kept, emptied)
  std::unordered_set<MapPointPtr> points;
  uint64_t next_point_id = 1, next_keyframe_id = 0;
  KeyFrame* first = nullptr;
  size_t good_keyframes = 0;  // keyframes not culled (kept, not counted per frame)

  std::vector<KeyFrame*> GoodKeyFrames() const;
  KeyFrame* AddKeyFrame(std::unique_ptr<KeyFrame> kf);
  void AddObservation(const MapPointPtr& point, KeyFrame* kf, int index);
  void EraseObservation(const MapPointPtr& point, KeyFrame* kf);
  void SetBad(const MapPointPtr& point);
  // Merges `from` into `into` (keeps `into`); both must be in the map.
  void Replace(const MapPointPtr& from, const MapPointPtr& into);
  void UpdateConnections(KeyFrame* kf);
  void UpdatePointStatistics(MapPoint* point, const ScalePyramid& pyramid);
  void SetKeyFrameBad(KeyFrame* kf);
};

// Whether EGOEXO_SLAM_DEBUG is set: per-frame internals on stderr (read once, not per frame).
bool DebugLog();

// Number of differing bits of two 256-bit ORB descriptors.
int DescriptorDistance(const uint8_t* a, const uint8_t* b);

}  // namespace egoexo::slam::internal
