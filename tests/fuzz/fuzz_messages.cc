// Fuzz target for what a client sends (issue 22): the text-message parser and the binary frame
// header parser (which the page and our test clients run on what the server sends). Neither may
// crash, hang or leak; a view it accepts must lie within the limits it was given, and a header
// it accepts must serialize back to the same bytes.
//
// With clang: cmake -DEGOEXO_LIBFUZZER=ON, then build/bin/fuzz_messages proto/examples/valid.
// Without it (GCC, CI) fuzz_driver.cc mutates the seeds deterministically (ctest
// fuzz_messages_smoke, seeded with proto/examples).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <variant>
#include <vector>

#include "egoexo/proto/frame_header.h"
#include "egoexo/proto/messages.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace egoexo::proto;
  const ViewLimits limits;
  const auto parsed =
      ParseClientMessage(std::string_view(reinterpret_cast<const char*>(data), size), limits);
  if (parsed.ok()) {
    if (const auto* v = std::get_if<View>(&parsed.value())) {
      if (v->width < 16 || v->width > limits.max_width || v->height < 16 ||
          v->height > limits.max_height || v->max_fps < 1 || v->max_fps > limits.max_fps ||
          v->quality < 1 || v->quality > 100 || !(v->distance_m >= 0.2 && v->distance_m <= 500))
        __builtin_trap();
    }
  } else if (parsed.error().code.empty()) {
    __builtin_trap();  // every error has a code for the client
  }
  const auto header = ParseFrameHeader(data, size);
  if (header.ok()) {
    std::vector<uint8_t> again(kFrameHeaderBytes);
    SerializeFrameHeader(header.value(), again.data());
    if (std::memcmp(again.data(), data, kFrameHeaderBytes) != 0) __builtin_trap();
  }
  return 0;
}

// A valid frame header (the JSON seeds come from proto/examples).
std::vector<std::vector<uint8_t>> FuzzSeeds() {
  egoexo::proto::FrameHeader h;
  h.width = 640;
  h.height = 480;
  h.jpeg_bytes = 4;
  std::vector<uint8_t> frame(egoexo::proto::kFrameHeaderBytes + 4, 0xff);
  egoexo::proto::SerializeFrameHeader(h, frame.data());
  return {frame};
}
