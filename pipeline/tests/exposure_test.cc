#include "egoexo/pipeline/exposure.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "egoexo/common/error.h"

namespace egoexo::pipeline {
namespace {

ImageRgb8 Filled(int width, int height, uint8_t r, uint8_t g, uint8_t b) {
  ImageRgb8 image(width, height);
  for (size_t i = 0; i < image.rgb.size(); i += 3) {
    image.rgb[i] = r;
    image.rgb[i + 1] = g;
    image.rgb[i + 2] = b;
  }
  return image;
}

TEST(Exposure, WhiteBlackAndAPictureInBetween) {
  EXPECT_EQ(ClassifyExposure(Filled(64, 48, 255, 255, 255)), Exposure::kBlownOut);
  EXPECT_EQ(ClassifyExposure(Filled(64, 48, 2, 3, 4)), Exposure::kBlack);
  EXPECT_EQ(ClassifyExposure(Filled(64, 48, 20, 80, 90)), Exposure::kOk);  // murky water
  // Saturated in red only (luma ~76) is not white.
  EXPECT_EQ(ClassifyExposure(Filled(64, 48, 255, 0, 0)), Exposure::kOk);
  EXPECT_EQ(ClassifyExposure(ImageRgb8()), Exposure::kUnknown);
}

TEST(Exposure, TheShareOfWhitePixelsDecides) {
  // The top rows white, the rest a dim seabed: blown out from 60 % of the sampled rows (every
  // 4th from row 2) on: 28 rows white are 7 of 12 sampled, 32 are 8.
  for (const auto& [white_rows, expected] : {std::pair{20, Exposure::kOk},
                                             {28, Exposure::kOk},
                                             {32, Exposure::kBlownOut},
                                             {48, Exposure::kBlownOut}}) {
    ImageRgb8 image = Filled(64, 48, 40, 60, 70);
    std::fill(image.rgb.begin(), image.rgb.begin() + white_rows * 64 * 3, uint8_t{255});
    EXPECT_EQ(ClassifyExposure(image), expected) << white_rows << " white rows of 48";
  }
}

TEST(Exposure, OptionsAreChecked) {
  ExposureOptions o;
  EXPECT_NO_THROW(o.Check());
  o.dark_level = 250;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.blown_out_fraction = 0;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.stride = 0;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace egoexo::pipeline
