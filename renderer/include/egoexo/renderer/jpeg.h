// JPEG encoding and decoding through libjpeg-turbo's TurboJPEG API (hidden behind a pimpl).
//
// Threading: one codec per thread; a codec is not safe to share.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/common/image.h"

namespace egoexo {

class JpegCodec {
 public:
  JpegCodec();
  ~JpegCodec();
  JpegCodec(const JpegCodec&) = delete;
  JpegCodec& operator=(const JpegCodec&) = delete;

  // Appends the JPEG of `image` (quality 1-100, 4:2:0 chroma) to `out`.
  void Encode(const ImageRgb8& image, int quality, std::vector<uint8_t>* out);
  // Decodes a JPEG into RGB; an Error names what was wrong with the bytes. Refuses, before
  // decoding, images of over 2^26 pixels (a few bytes can claim 65535x65535).
  Expected<ImageRgb8> Decode(const uint8_t* data, size_t size);
  // The width and height a JPEG's header states, without decoding it. `data` needs to hold the
  // bytes up to the frame header (SOF), usually the first kilobytes.
  Expected<std::pair<int, int>> Size(const uint8_t* data, size_t size);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace egoexo
