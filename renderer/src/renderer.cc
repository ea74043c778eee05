// What both backends share: the pipelined-render default, the backend names, the factory.
#include "egoexo/renderer/renderer.h"

#include "egoexo/common/error.h"

namespace egoexo {

void RendererOptions::Check() const {
  if (egl_platform != "auto" && egl_platform != "device" && egl_platform != "surfaceless") {
    throw InputError("EGL platform must be auto, device or surfaceless, got '" + egl_platform +
                     "'");
  }
  if (num_threads < 0 || num_threads > 256) {
    throw InputError("renderer threads must be within [0, 256] (0 = all), got " +
                     std::to_string(num_threads));
  }
  if (tile_px < 4 || tile_px % 4 != 0 || tile_px > 256) {
    throw InputError("renderer tile size must be a multiple of 4 within [4, 256], got " +
                     std::to_string(tile_px));
  }
}

bool Renderer::RenderUnless(const RenderCamera& camera, ImageRgb8* out,
                            const std::function<bool()>& cancelled) {
  (void)cancelled;
  Render(camera, out);
  return true;
}

void Renderer::Submit(const RenderCamera& camera) {
  EGOEXO_CHECK(submitted_.size() < 2);  // Collect() the older view first
  submitted_.emplace_back();
  Render(camera, &submitted_.back());
}

void Renderer::Collect(ImageRgb8* out) {
  EGOEXO_CHECK(!submitted_.empty());  // a Submit() first
  std::swap(*out, submitted_.front());
  submitted_.erase(submitted_.begin());
}

std::optional<RendererBackend> ParseRendererBackend(const std::string& name) {
  if (name == "embree") return RendererBackend::kEmbree;
  if (name == "egl") return RendererBackend::kEgl;
  return std::nullopt;
}

std::unique_ptr<Renderer> CreateRenderer(const RendererOptions& options,
                                         std::string* fallback_reason) {
  if (options.backend == RendererBackend::kEgl) {
    try {
      return CreateEglRenderer(options);
    } catch (const InputError& e) {
      if (fallback_reason) *fallback_reason = e.what();
    }
  }
  return CreateEmbreeRenderer(options);
}

}  // namespace egoexo
