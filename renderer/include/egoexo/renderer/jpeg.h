// JPEG encoding and decoding through libjpeg-turbo's TurboJPEG API (hidden behind a pimpl).
//
// Threading: one codec per thread; a codec is not safe to share.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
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
  // Decodes a JPEG into RGB; an Error names what was wrong with the bytes.
  Expected<ImageRgb8> Decode(const uint8_t* data, size_t size);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace egoexo
