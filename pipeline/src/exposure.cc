#include "egoexo/pipeline/exposure.h"

#include "egoexo/common/error.h"

namespace egoexo::pipeline {

const char* ToString(Exposure exposure) {
  switch (exposure) {
    case Exposure::kOk:
      return "ok";
    case Exposure::kBlownOut:
      return "blown_out";
    case Exposure::kBlack:
      return "black";
    case Exposure::kUnknown:
      break;
  }
  return "unknown";
}

void ExposureOptions::Check() const {
  if (saturated_level < 1 || saturated_level > 255 || dark_level < 0 ||
      dark_level >= saturated_level)
    throw InputError("exposure: need 0 <= dark_level < saturated_level <= 255");
  if (!(blown_out_fraction > 0 && blown_out_fraction <= 1) ||
      !(black_fraction > 0 && black_fraction <= 1))
    throw InputError("exposure: the fractions must be in (0, 1]");
  if (stride < 1 || stride > 64) throw InputError("exposure: stride must be in [1, 64]");
}

Exposure ClassifyExposure(const ImageRgb8& image, const ExposureOptions& options) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() < static_cast<size_t>(image.width) * image.height * 3)
    return Exposure::kUnknown;
  long white = 0, black = 0, n = 0;
  for (int y = options.stride / 2; y < image.height; y += options.stride) {
    const uint8_t* row = image.rgb.data() + static_cast<size_t>(y) * image.width * 3;
    for (int x = options.stride / 2; x < image.width; x += options.stride) {
      const uint8_t* p = row + 3 * x;
      const int luma = (299 * p[0] + 587 * p[1] + 114 * p[2]) / 1000;
      white += luma >= options.saturated_level;
      black += luma <= options.dark_level;
      ++n;
    }
  }
  if (n == 0) return Exposure::kUnknown;
  if (white >= options.blown_out_fraction * n) return Exposure::kBlownOut;
  if (black >= options.black_fraction * n) return Exposure::kBlack;
  return Exposure::kOk;
}

}  // namespace egoexo::pipeline
