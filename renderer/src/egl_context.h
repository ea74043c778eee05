// A headless OpenGL ES 3 context through EGL, with no window system: an EGL device when a GPU
// driver offers one, else Mesa's surfaceless platform (llvmpipe on the CPU). Internal to
// renderer/; the public headers never include EGL.
//
// Threading: a context is current on at most one thread at a time. Callers wrap every use in a
// `Current` scope, which makes it current on the calling thread and releases it at the end, so a
// renderer built on one thread may be used on another (never on two at once).
#pragma once

#include <memory>
#include <string>

namespace egoexo::render_internal {

struct EglContextOptions {
  // Preferred EGL platform: "auto" (a hardware EGL device if one is present, else surfaceless),
  // "device" (hardware only), "surfaceless" (Mesa's platform: llvmpipe, or a GPU's DRI driver).
  std::string platform = "auto";
  // llvmpipe rasterizer threads (LP_NUM_THREADS) when the process opens its first EGL display;
  // 0 = llvmpipe's default (all cores). Ignored when LP_NUM_THREADS is already set.
  int software_threads = 0;
};

class EglContext {
 public:
  // Opens a display and creates a GLES 3 context. Throws InputError with what failed (no EGL,
  // no platform, no GLES 3 context).
  explicit EglContext(const EglContextOptions& options);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  // "EGL <platform>: <GL_RENDERER> (<GL_VERSION>)", e.g. "EGL surfaceless: llvmpipe (LLVM
  // 15.0.6, 256 bits) (OpenGL ES 3.2 Mesa 22.3.6)".
  const std::string& description() const { return description_; }

  // Makes the context current for the scope. If that fails (a lost context, no memory) `ok()`
  // is false, the failure is reported once, and the caller skips its GL work.
  class Current {
   public:
    explicit Current(EglContext* context);
    ~Current();
    Current(const Current&) = delete;
    Current& operator=(const Current&) = delete;
    bool ok() const { return ok_; }

   private:
    EglContext* context_;
    bool was_current_;  // nested scope on the same thread: leave it current
    bool ok_ = true;
  };

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string description_;
};

}  // namespace egoexo::render_internal
