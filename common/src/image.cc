#include "egoexo/common/image.h"

#include <cstdlib>

#include "egoexo/common/check.h"

namespace egoexo {

std::optional<Eigen::Vector2d> ChangedPixelCentroid(const ImageRgb8& a, const ImageRgb8& b,
                                                    int threshold) {
  EGOEXO_CHECK(a.width == b.width && a.height == b.height);
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int count = 0;
  for (int y = 0; y < a.height; ++y) {
    for (int x = 0; x < a.width; ++x) {
      int diff = 0;
      for (int k = 0; k < 3; ++k) diff += std::abs(a.Pixel(x, y)[k] - b.Pixel(x, y)[k]);
      if (diff > threshold) {
        sum += Eigen::Vector2d(x, y);
        ++count;
      }
    }
  }
  if (count == 0) return std::nullopt;
  return sum / count;
}

}  // namespace egoexo
