#include "orb_extractor.h"

#include <algorithm>
#include <cmath>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "egoexo/common/check.h"

namespace egoexo::slam::internal {
namespace {

constexpr int kEdgePx = 19;     // no keypoint closer to a level's border (BRIEF patch + blur)
constexpr int kHalfPatch = 15;  // orientation patch radius (ORB: 31 x 31 patch)

// Orientation by the intensity centroid of a circular patch (Rublee et al. 2011).
float IcAngle(const cv::Mat& image, cv::Point2f pt, const std::vector<int>& umax) {
  int m01 = 0, m10 = 0;
  const uint8_t* center = &image.at<uint8_t>(cvRound(pt.y), cvRound(pt.x));
  for (int u = -kHalfPatch; u <= kHalfPatch; ++u) m10 += u * center[u];
  const int step = static_cast<int>(image.step1());
  for (int v = 1; v <= kHalfPatch; ++v) {
    int v_sum = 0;
    const int d = umax[v];
    for (int u = -d; u <= d; ++u) {
      const int val_plus = center[u + v * step], val_minus = center[u - v * step];
      v_sum += (val_plus - val_minus);
      m10 += u * (val_plus + val_minus);
    }
    m01 += v * v_sum;
  }
  float angle = cv::fastAtan2(static_cast<float>(m01), static_cast<float>(m10));
  return angle;
}

}  // namespace

struct OrbExtractor::Impl {
  OrbOptions options;
  Calibration calibration;
  cv::Ptr<cv::ORB> orb;
  cv::Ptr<cv::CLAHE> clahe;  // null when off
  std::vector<int> umax;
  std::vector<int> per_level;
};

OrbExtractor::OrbExtractor(const OrbOptions& options, const Calibration& calibration)
    : impl_(std::make_unique<Impl>()),
      pyramid_(ScalePyramid::Make(options.levels, options.scale_factor)) {
  impl_->options = options;
  impl_->calibration = calibration;
  impl_->orb =
      cv::ORB::create(options.features, static_cast<float>(options.scale_factor), options.levels,
                      kEdgePx, 0, 2, cv::ORB::HARRIS_SCORE, 31, options.fast_threshold);
  if (options.clahe_clip_limit > 0) {
    impl_->clahe = cv::createCLAHE(options.clahe_clip_limit,
                                   cv::Size(options.clahe_tiles, options.clahe_tiles));
  }
  impl_->umax.resize(kHalfPatch + 1);
  const int vmax = cvFloor(kHalfPatch * std::sqrt(2.0) / 2 + 1);
  const int vmin = cvCeil(kHalfPatch * std::sqrt(2.0) / 2);
  for (int v = 0; v <= vmax; ++v)
    impl_->umax[v] = cvRound(std::sqrt(kHalfPatch * kHalfPatch - v * v));
  for (int v = kHalfPatch, v0 = 0; v >= vmin; --v) {
    while (impl_->umax[v0] == impl_->umax[v0 + 1]) ++v0;
    impl_->umax[v] = v0;
    ++v0;
  }
  // Features per level in geometric progression (more at the fine levels, ORB-SLAM).
  const double f = 1.0 / options.scale_factor;
  double per = options.features * (1 - f) / (1 - std::pow(f, options.levels));
  int total = 0;
  for (int i = 0; i < options.levels - 1; ++i) {
    impl_->per_level.push_back(static_cast<int>(std::round(per)));
    total += impl_->per_level.back();
    per *= f;
  }
  impl_->per_level.push_back(std::max(0, options.features - total));
}

OrbExtractor::~OrbExtractor() = default;

namespace {

// The fraction of cells (cell_px, at half resolution) with a FAST corner at fast_threshold: how
// well the image feeds the extractor as it is.
double StrongCellFraction(const cv::Mat& gray, const OrbOptions& o) {
  cv::Mat half;
  cv::resize(gray, half, cv::Size(gray.cols / 2, gray.rows / 2), 0, 0, cv::INTER_AREA);
  std::vector<cv::KeyPoint> corners;
  cv::FAST(half, corners, o.fast_threshold, true);
  const int cols = std::max(1, half.cols / o.cell_px), rows = std::max(1, half.rows / o.cell_px);
  std::vector<bool> strong(cols * rows, false);
  for (const cv::KeyPoint& kp : corners) {
    const int c = std::min(cols - 1, static_cast<int>(kp.pt.x) / o.cell_px);
    const int r = std::min(rows - 1, static_cast<int>(kp.pt.y) / o.cell_px);
    strong[r * cols + c] = true;
  }
  return static_cast<double>(std::count(strong.begin(), strong.end(), true)) / strong.size();
}

}  // namespace

std::shared_ptr<Features> OrbExtractor::Extract(const cv::Mat& image_gray, const cv::Mat& bgr,
                                                const cv::Mat& mask, cv::Mat* feature_image) const {
  EGOEXO_CHECK(image_gray.type() == CV_8UC1);
  const OrbOptions& o = impl_->options;
  // Corners, orientations and descriptors all from the equalised image (BRIEF compares
  // intensities within a patch, so the local remapping changes little for a patch seen again).
  // Only where the image starves FAST: equalising a well-exposed image amplifies its noise and
  // its repetitive texture (KITTI 0.154 -> 0.158 m, SUBVO's tiled pool 3 -> 4 maps; docs/SLAM.md).
  // A new buffer for the equalised image: `image_gray` is the caller's (the frame's thumbnail is
  // made from it, and a grey input frame is the caller's own image).
  const bool equalise =
      impl_->clahe && (o.clahe_max_strong_cells >= 1 ||
                       StrongCellFraction(image_gray, o) <= o.clahe_max_strong_cells);
  cv::Mat gray;
  if (equalise) {
    impl_->clahe->apply(image_gray, gray);
  } else {
    gray = image_gray;
  }
  if (feature_image) *feature_image = gray;
  std::vector<cv::KeyPoint> all;
  cv::Mat level_image = gray;
  for (int level = 0; level < o.levels; ++level) {
    if (level > 0) {
      const double s = pyramid_.scale[level];
      cv::resize(gray, level_image, cv::Size(cvRound(gray.cols / s), cvRound(gray.rows / s)), 0, 0,
                 cv::INTER_LINEAR);
    }
    const int w = level_image.cols, h = level_image.rows;
    if (w <= 2 * kEdgePx + 8 || h <= 2 * kEdgePx + 8) break;
    std::vector<cv::KeyPoint> corners;
    const cv::Rect inner(kEdgePx - 3, kEdgePx - 3, w - 2 * kEdgePx + 6, h - 2 * kEdgePx + 6);
    cv::FAST(level_image(inner), corners, o.fast_min_threshold, true);
    const int want = impl_->per_level[level];
    // Threshold cells (~cell_px): a cell keeps its strong corners if it has any, else the weak
    // ones. Distribution cells (about want / 2 of them): the strongest corner of every cell is
    // taken before any cell gives its second, strongest first within a round.
    auto grid_of = [&](double cell) {
      const int cols = std::max(1, static_cast<int>((w - 2 * kEdgePx) / cell));
      const int rows = std::max(1, static_cast<int>((h - 2 * kEdgePx) / cell));
      return std::pair<int, int>(cols, rows);
    };
    const auto [tcols, trows] = grid_of(o.cell_px);
    const double dist_cell = std::max<double>(
        o.cell_px, std::sqrt((w - 2.0 * kEdgePx) * (h - 2.0 * kEdgePx) / std::max(1, want / 2)));
    const auto [dcols, drows] = grid_of(dist_cell);
    const double s = pyramid_.scale[level];
    std::vector<bool> cell_strong(tcols * trows, false);
    std::vector<cv::KeyPoint> kept;
    auto cell_index = [&](const cv::KeyPoint& kp, int cols, int rows) {
      const int c =
          std::min(cols - 1, static_cast<int>((kp.pt.x - kEdgePx) * cols / (w - 2 * kEdgePx)));
      const int r =
          std::min(rows - 1, static_cast<int>((kp.pt.y - kEdgePx) * rows / (h - 2 * kEdgePx)));
      return r * cols + c;
    };
    for (cv::KeyPoint kp : corners) {
      kp.pt.x += inner.x;
      kp.pt.y += inner.y;
      if (kp.pt.x < kEdgePx || kp.pt.y < kEdgePx || kp.pt.x >= w - kEdgePx ||
          kp.pt.y >= h - kEdgePx) {
        continue;
      }
      if (!mask.empty() && mask.at<uint8_t>(std::min(gray.rows - 1, cvRound(kp.pt.y * s)),
                                            std::min(gray.cols - 1, cvRound(kp.pt.x * s))) == 0) {
        continue;
      }
      if (kp.response >= o.fast_threshold) cell_strong[cell_index(kp, tcols, trows)] = true;
      kept.push_back(kp);
    }
    std::vector<std::vector<cv::KeyPoint>> cells(dcols * drows);
    for (const cv::KeyPoint& kp : kept) {
      if (kp.response < o.fast_threshold && cell_strong[cell_index(kp, tcols, trows)]) continue;
      cells[cell_index(kp, dcols, drows)].push_back(kp);
    }
    for (auto& cell : cells) {
      std::sort(cell.begin(), cell.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
        return a.response > b.response;
      });
    }
    std::vector<cv::KeyPoint> chosen;
    for (size_t rank = 0; static_cast<int>(chosen.size()) < want; ++rank) {
      std::vector<cv::KeyPoint> round;
      for (const auto& cell : cells) {
        if (rank < cell.size()) round.push_back(cell[rank]);
      }
      if (round.empty()) break;
      std::sort(round.begin(), round.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
        return a.response > b.response;
      });
      for (const cv::KeyPoint& kp : round) {
        if (static_cast<int>(chosen.size()) >= want) break;
        chosen.push_back(kp);
      }
    }
    for (cv::KeyPoint& kp : chosen) {
      kp.angle = IcAngle(level_image, kp.pt, impl_->umax);
      kp.octave = level;
      kp.size = static_cast<float>(31 * s);
      kp.pt.x = static_cast<float>(kp.pt.x * s);
      kp.pt.y = static_cast<float>(kp.pt.y * s);
      all.push_back(kp);
    }
  }

  auto features = std::make_shared<Features>();
  features->equalised = equalise;
  cv::Mat descriptors;
  // OpenCV computes rBRIEF at each keypoint's octave with our angles; it may drop keypoints too
  // close to a border, so positions are read back from the vector it returns.
  impl_->orb->compute(gray, all, descriptors);
  features->keypoints = std::move(all);
  features->descriptors = descriptors;
  const size_t n = features->keypoints.size();
  std::vector<Eigen::Vector2d> uv(n);
  for (size_t i = 0; i < n; ++i) uv[i] = {features->keypoints[i].pt.x, features->keypoints[i].pt.y};
  const Calibration& cal = impl_->calibration;
  features->un = cal.UndistortToPixels(uv);
  features->colours_bgr.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const cv::Point p(cvRound(features->keypoints[i].pt.x), cvRound(features->keypoints[i].pt.y));
    if (!bgr.empty() && bgr.type() == CV_8UC3) {
      features->colours_bgr[i] = bgr.at<cv::Vec3b>(p);
    } else {
      const uint8_t g = image_gray.at<uint8_t>(p);  // the image's own grey, not the equalised
      features->colours_bgr[i] = {g, g, g};
    }
  }
  // Grid over the undistorted keypoints' bounds.
  double min_u = 0, min_v = 0, max_u = cal.K.width, max_v = cal.K.height;
  for (const auto& p : features->un) {
    min_u = std::min(min_u, p.x());
    min_v = std::min(min_v, p.y());
    max_u = std::max(max_u, p.x());
    max_v = std::max(max_v, p.y());
  }
  features->grid_cell_px = 20;
  features->grid_min_u = min_u;
  features->grid_min_v = min_v;
  features->grid_cols = static_cast<int>(std::ceil((max_u - min_u) / 20)) + 1;
  features->grid_rows = static_cast<int>(std::ceil((max_v - min_v) / 20)) + 1;
  features->grid.assign(features->grid_cols * features->grid_rows, {});
  for (size_t i = 0; i < n; ++i) {
    const int c = static_cast<int>((features->un[i].x() - min_u) / 20);
    const int r = static_cast<int>((features->un[i].y() - min_v) / 20);
    features->grid[r * features->grid_cols + c].push_back(static_cast<int>(i));
  }
  return features;
}

}  // namespace egoexo::slam::internal
