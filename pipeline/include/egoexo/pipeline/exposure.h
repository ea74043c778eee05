// Whether a camera image shows anything (issue 23: in the dive demo the camera whites out near
// the floor, under the vehicle's own lights, and nothing warned the pilot). A pure function of
// the image, computed once per camera frame where the frame is encoded.
//
// Threading: free functions; any thread.
#pragma once

#include <string>

#include "egoexo/common/image.h"

namespace egoexo::pipeline {

enum class Exposure {
  kUnknown,  // not measured (a replayed JPEG)
  kOk,
  kBlownOut,  // most of the picture is white: lights too close to the floor, the sun
  kBlack,     // most of the picture is black: lights off, the lens covered, no signal
};
const char* ToString(Exposure exposure);  // "unknown", "ok", "blown_out", "black"

struct ExposureOptions {
  int saturated_level = 250;        // luma (0-255) at or above which a pixel is white
  int dark_level = 10;              // luma at or below which a pixel is black
  double blown_out_fraction = 0.6;  // this share of white pixels: blown out
  double black_fraction = 0.95;     // this share of black pixels: black
  int stride = 4;                   // every stride-th pixel in x and y (1/16 of them)
  void Check() const;               // throws InputError
};

// Luma (Rec. 601, integer) of the sampled pixels, classified by `options`.
Exposure ClassifyExposure(const ImageRgb8& image, const ExposureOptions& options = {});

}  // namespace egoexo::pipeline
