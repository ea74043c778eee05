// The ORB extractor's contrast equalisation of dim images (docs/SLAM.md, "Dim images
// contrast-equalised"): which images it equalises, and that it leaves the caller's image alone.
#include "../src/orb_extractor.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

namespace egoexo::slam::internal {
namespace {

// Blurred noise (blobs and corners everywhere) mapped to grey levels [lo, hi].
cv::Mat Texture(int lo, int hi) {
  cv::Mat noise(480, 640, CV_8U);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 2.0);
  cv::Mat out;
  cv::normalize(noise, out, lo, hi, cv::NORM_MINMAX);
  return out;
}

Calibration TestCalibration() {
  Calibration c;
  c.K = PinholeIntrinsics::FromHorizontalFov(80, 640, 480);
  return c;
}

OrbOptions Equalising() {
  OrbOptions o;
  o.clahe_clip_limit = 2.0;
  return o;
}

TEST(OrbExtractor, EqualisesADimImageAndLeavesTheCallersImageAlone) {
  const cv::Mat dim = Texture(13, 37);
  const cv::Mat before = dim.clone();
  const OrbExtractor extractor(Equalising(), TestCalibration());
  const auto f = extractor.Extract(dim, cv::Mat(), cv::Mat());
  EXPECT_TRUE(f->equalised);
  EXPECT_GT(f->size(), 500u);
  EXPECT_EQ(cv::norm(dim, before, cv::NORM_INF), 0) << "the input image was written to";
  // Grey-only input: the colours are the image's own levels, not the equalised ones.
  for (const cv::Vec3b& c : f->colours_bgr) {
    EXPECT_GE(c[0], 13);
    EXPECT_LE(c[0], 37);
  }
}

TEST(OrbExtractor, TakesAWellExposedImageAsItIs) {
  const OrbExtractor extractor(Equalising(), TestCalibration());
  EXPECT_FALSE(extractor.Extract(Texture(0, 255), cv::Mat(), cv::Mat())->equalised);
  OrbOptions off;  // clip limit 0: never
  const OrbExtractor plain(off, TestCalibration());
  EXPECT_FALSE(plain.Extract(Texture(13, 37), cv::Mat(), cv::Mat())->equalised);
}

}  // namespace
}  // namespace egoexo::slam::internal
