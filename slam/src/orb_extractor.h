// ORB features spread over a grid of cells at every pyramid level (ORB-SLAM's extractor):
// FAST with a high threshold in each cell, falling back to a low one where a cell found nothing
// (dark or textureless water), then the strongest corners taken cell by cell in turn so that no
// region starves. Descriptors are OpenCV's rotated BRIEF at each keypoint's level. Before all of
// it, in an image that starves FAST (few cells with a corner at the high threshold), local
// contrast equalisation (CLAHE): FAST's thresholds are absolute grey levels, and dim, murky
// water or a lamp's hot spot leaves whole regions a few levels deep.
//
// Threading: one extractor per thread (it keeps an OpenCV ORB object).
#pragma once

#include <memory>
#include <opencv2/core.hpp>

#include "egoexo/slam/calibration.h"
#include "map_types.h"

namespace egoexo::slam::internal {

struct OrbOptions {
  int features = 1000;          // per image (ORB-SLAM: 1000 at 640x480, 2000 at KITTI size)
  int levels = 8;               // pyramid levels
  double scale_factor = 1.2;    // between levels
  int fast_threshold = 20;      // FAST threshold, intensity levels
  int fast_min_threshold = 7;   // fallback inside cells that found nothing
  int cell_px = 30;             // grid cell, pixels at each level
  double clahe_clip_limit = 0;  // CLAHE clip limit (OpenCV's units); 0 = the image as it is
  int clahe_tiles = 8;          // CLAHE tiles across (and down) the image
  // Equalise an image when at most this fraction of its cells (cell_px at half resolution) hold
  // a FAST corner at fast_threshold; 1 = every image.
  double clahe_max_strong_cells = 0.2;
};

class OrbExtractor {
 public:
  OrbExtractor(const OrbOptions& options, const Calibration& calibration);
  ~OrbExtractor();
  // `image` is 8-bit grey (colour taken from `bgr` when given); `mask` (optional, same size,
  // CV_8U) is zero where no features may be taken. `feature_image`, when given, receives the
  // grey image the features were taken from (the equalised one for a dim image; else `gray`).
  std::shared_ptr<Features> Extract(const cv::Mat& gray, const cv::Mat& bgr, const cv::Mat& mask,
                                    cv::Mat* feature_image = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  ScalePyramid pyramid_;
};

}  // namespace egoexo::slam::internal
