// 8-bit RGB image, row-major, tightly packed (3 bytes per pixel, `width * 3` bytes per row).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

namespace egoexo {

struct ImageRgb8 {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;

  ImageRgb8() = default;
  ImageRgb8(int w, int h) : width(w), height(h), rgb(static_cast<size_t>(w) * h * 3, 0) {}
  void Resize(int w, int h) {
    width = w;
    height = h;
    rgb.resize(static_cast<size_t>(w) * h * 3);
  }
  uint8_t* Pixel(int col, int row) {
    return rgb.data() + (static_cast<size_t>(row) * width + col) * 3;
  }
  const uint8_t* Pixel(int col, int row) const {
    return rgb.data() + (static_cast<size_t>(row) * width + col) * 3;
  }
};

// Mean pixel position (col, row) of the pixels whose RGB differs between `a` and `b` (same size)
// by more than `threshold` (summed over the channels); none if no pixel does. Used to find where
// something was drawn (a marker, the ROV) by comparing renders with and without it.
std::optional<Eigen::Vector2d> ChangedPixelCentroid(const ImageRgb8& a, const ImageRgb8& b,
                                                    int threshold);

}  // namespace egoexo
