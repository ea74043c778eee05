// Bridging a gap: placing a frame that tracking by projection could not place (sparse video, a
// dropped stretch, a fast turn) by AKAZE features instead of ORB. On periodic texture (SUBVO's
// tiled pool) ORB's FAST corners and their descriptors alias after a gap: across 13 s (frames
// 88-89) ORB's largest essential-matrix consensus was 23 matches, AKAZE's 556 of 803, SIFT's 119
// of 266 (docs/SLAM.md, SUBVO). AKAZE's blobs in a nonlinear scale space are what the dataset's
// own reference odometry uses; they cost tens of ms per frame at 640 px wide, so only frames
// that tracking failed on, or that come after a gap, pay for them.
//
// AKAZE points are triangulated between two frames placed in the map (tracked, or bridged
// themselves: a chain while lost), so they are in map units, matched into the new frame, and the
// frame's pose found by EPnP in RANSAC, or, when that finds no consensus, by two-view geometry
// to the last frame (the essential matrix's motion or one of the homography's decompositions)
// with the step's length from those points' depths.
//
// Threading: the tracking thread only (it keeps the features of the frames it saw last).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <optional>

#include "egoexo/common/transform.h"
#include "egoexo/slam/calibration.h"

namespace egoexo::slam::internal {

struct GapBridgeOptions {
  // AKAZE's detector response threshold (OpenCV's default 0.001 finds too few blobs on dim,
  // low-contrast water; 0.0003 gave SUBVO's frames 5-8 thousand).
  double akaze_threshold = 0.0003;
  int max_width_px = 640;          // wider images are downscaled for AKAZE (speed; see Extract)
  double ratio = 0.75;             // Lowe's ratio test (Hamming distances)
  double max_error_px = 2.0;       // triangulation and PnP reprojection threshold, pixels of K
  double min_parallax_deg = 0.5;   // of a triangulated point
  int min_points = 30;             // triangulated points matched into the new frame
  int min_inliers = 20;            // PnP inliers, or two-view (E or H) inliers
  int min_scale_points = 8;        // triangulated points that give a two-view motion's scale
  double max_scale_spread = 0.25;  // their median relative deviation from the median scale
  void Check() const;              // throws InputError naming the bad field
};

// A frame with a pose in the map: its id (to keep its features), image and pose.
struct BridgeFrame {
  uint64_t id = 0;
  cv::Mat gray;
  Isometry3 T_cam_world = Isometry3::Identity();
};

class GapBridge {
 public:
  GapBridge(const Calibration& calibration, const cv::Mat& mask, const GapBridgeOptions& options);
  ~GapBridge();
  // T_cam_world of the frame `cur_id` (image `gray_cur`) from AKAZE points triangulated between
  // `before` and `last`, or nullopt with `*why` saying why not.
  struct Placed {
    Isometry3 T_cam_world;
    // By PnP on the triangulated points (the whole pose from 3D points), not by two-view
    // geometry and depths (rotation and direction from 2D only: the weaker of the two).
    bool by_pnp = false;
  };
  // Never throws: an OpenCV error on a degenerate image or match set is a failure to place.
  std::optional<Placed> Locate(const BridgeFrame& before, const BridgeFrame& last, uint64_t cur_id,
                               const cv::Mat& gray_cur, const char** why);

 private:
  std::optional<Placed> LocateOrThrow(const BridgeFrame& before, const BridgeFrame& last,
                                      uint64_t cur_id, const cv::Mat& gray_cur, const char** why);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace egoexo::slam::internal
