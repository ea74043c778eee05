#include "egoexo/renderer/jpeg.h"

#include <turbojpeg.h>

#include <string>
#include <vector>

#include "egoexo/common/check.h"

namespace egoexo {

struct JpegCodec::Impl {
  tjhandle compressor = tjInitCompress();
  tjhandle decompressor = tjInitDecompress();
  std::vector<uint8_t> scratch;  // the worst case for the largest image so far
  ~Impl() {
    if (compressor) tjDestroy(compressor);
    if (decompressor) tjDestroy(decompressor);
  }
};

JpegCodec::JpegCodec() : impl_(std::make_unique<Impl>()) {
  if (!impl_->compressor || !impl_->decompressor) {
    throw InputError(std::string("TurboJPEG could not start: ") + tjGetErrorStr());
  }
}

JpegCodec::~JpegCodec() = default;

void JpegCodec::Encode(const ImageRgb8& image, int quality, std::vector<uint8_t>* out) {
  EGOEXO_CHECK(quality >= 1 && quality <= 100 && image.width > 0 && image.height > 0);
  // Compress into the codec's scratch, sized for the worst case so that TurboJPEG never
  // reallocates, then append only the bytes used: `out` is often kept (a cached or buffered
  // frame), and compressing straight into it left each one holding the worst case's capacity,
  // about 0.9 MB for a 640x480 frame of ~10 KB (issue 22: 700 cached orbit frames, 650 MB).
  const unsigned long bound = tjBufSize(image.width, image.height, TJSAMP_420);
  if (impl_->scratch.size() < bound) impl_->scratch.resize(bound);
  unsigned char* dst = impl_->scratch.data();
  unsigned long jpeg_size = bound;
  const int rc =
      tjCompress2(impl_->compressor, image.rgb.data(), image.width, 0, image.height, TJPF_RGB, &dst,
                  &jpeg_size, TJSAMP_420, quality, TJFLAG_NOREALLOC | TJFLAG_FASTDCT);
  EGOEXO_CHECK(rc == 0);  // only fails on bad arguments: a bug
  out->insert(out->end(), impl_->scratch.data(), impl_->scratch.data() + jpeg_size);
}

Expected<std::pair<int, int>> JpegCodec::Size(const uint8_t* data, size_t size) {
  int width = 0, height = 0, subsamp = 0, colorspace = 0;
  if (tjDecompressHeader3(impl_->decompressor, data, size, &width, &height, &subsamp,
                          &colorspace) != 0) {
    return Error{"bad_jpeg", std::string("not a JPEG: ") + tjGetErrorStr2(impl_->decompressor)};
  }
  return std::pair<int, int>(width, height);
}

Expected<ImageRgb8> JpegCodec::Decode(const uint8_t* data, size_t size) {
  const auto header = Size(data, size);
  if (!header.ok()) return header.error();
  const auto [width, height] = header.value();
  if (width <= 0 || height <= 0 || static_cast<int64_t>(width) * height > (1 << 26)) {
    return Error{"bad_jpeg", "JPEG of " + std::to_string(width) + "x" + std::to_string(height) +
                                 " is empty or too large"};
  }
  ImageRgb8 image(width, height);
  if (tjDecompress2(impl_->decompressor, data, size, image.rgb.data(), width, 0, height, TJPF_RGB,
                    0) != 0) {
    return Error{"bad_jpeg", std::string("corrupt JPEG: ") + tjGetErrorStr2(impl_->decompressor)};
  }
  return image;
}

}  // namespace egoexo
