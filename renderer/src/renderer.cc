// What both backends share: the pipelined-render default, the backend names, the factory.
#include "egoexo/renderer/renderer.h"

#include "egoexo/common/error.h"

namespace egoexo {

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
      return CreateEglRenderer(options, options.egl_platform);
    } catch (const InputError& e) {
      if (fallback_reason) *fallback_reason = e.what();
    }
  }
  return CreateEmbreeRenderer(options);
}

}  // namespace egoexo
