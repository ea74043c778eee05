// Descriptor matching for the SLAM (ORB-SLAM's ORBmatcher, without a vocabulary): by
// projection into a window, brute force with a ratio test, and along epipolar lines for
// triangulation; a rotation-consistency histogram removes matches that disagree with the
// dominant in-plane rotation. Callers hold the map lock where map data is read.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "map_types.h"

namespace egoexo::slam::internal {

constexpr int kDescriptorHigh = 100;  // ORB-SLAM TH_HIGH: accept a match by projection
constexpr int kDescriptorLow = 50;    // TH_LOW: stricter, for new points and fusion

// Keeps the matches whose angle difference falls in the three most populated of 30 bins.
// `angle_diff_deg[i]` belongs to match i; returns the indices to drop.
std::vector<size_t> RotationInconsistent(const std::vector<float>& angle_diff_deg);

// Projects map points into `frame` (pose frame->T_cam_world) and matches each to the best
// unmatched keypoint within `radius_px` x scale of its predicted level. Returns matches made.
// `last_level` gives the level the point was seen at before (-1: predict from distance).
struct ProjectionQuery {
  MapPointPtr point;
  int last_level = -1;
  float last_angle = -1;       // angle of the previous observation (for the rotation check), or -1
  double radius_factor = 1.0;  // wider windows for points seen at a grazing angle
};
int SearchByProjection(const PinholeIntrinsics& K, const ScalePyramid& pyramid,
                       const std::vector<ProjectionQuery>& queries, double radius_px, double ratio,
                       bool check_rotation, Frame* frame);

// Brute-force kNN (k = 2) of `query` rows against `train` rows with the ratio test and a
// maximum distance; returns (query index, train index) pairs, one per train index.
std::vector<std::pair<int, int>> MatchRatio(const cv::Mat& query, const cv::Mat& train,
                                            double ratio, int max_distance);

// Two-view initialisation matching over consecutive video frames (ORB-SLAM's
// SearchForInitialization): each reference keypoint is looked for within `radius_px` of where
// it was last matched (`prev_uv`, updated), at its own level. Returns per reference keypoint the
// index in `cur` or -1.
std::vector<int> SearchForInitialization(const Features& ref, const Features& cur,
                                         std::vector<Eigen::Vector2d>* prev_uv, double radius_px);

// Matches unmatched keypoints of kf1 and kf2 near epipolar lines (undistorted pixels, F21 maps
// kf1 pixels to kf2 lines), for new map points.
std::vector<std::pair<int, int>> SearchForTriangulation(const PinholeIntrinsics& K,
                                                        const ScalePyramid& pyramid,
                                                        const KeyFrame& kf1, const KeyFrame& kf2,
                                                        const std::vector<bool>& free1,
                                                        const std::vector<bool>& free2);

// Projects `points` into `kf` and merges: a keypoint without a point gets the observation; one
// with a different point keeps the one with more observations. Returns merges + additions.
int Fuse(const PinholeIntrinsics& K, const ScalePyramid& pyramid, Map* map, KeyFrame* kf,
         const std::vector<MapPointPtr>& points, double radius_px);

}  // namespace egoexo::slam::internal
