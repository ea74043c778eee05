#include "egl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include "egoexo/common/error.h"

namespace egoexo::render_internal {
namespace {

std::string EglErrorName(EGLint e) {
  switch (e) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    default: {
      char buf[32];
      std::snprintf(buf, sizeof(buf), "EGL error 0x%x", e);
      return buf;
    }
  }
}

bool HasExtension(const char* list, const char* name) {
  if (!list) return false;
  const size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)); p += n) {
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  }
  return false;
}

// llvmpipe reads LP_NUM_THREADS when its screen is created (the process's first display).
void SetSoftwareThreads(int threads) {
  static std::once_flag once;
  std::call_once(once, [threads] {
    if (threads > 0 && !std::getenv("LP_NUM_THREADS")) {
      setenv("LP_NUM_THREADS", std::to_string(threads).c_str(), 0);
    }
  });
}

}  // namespace

struct EglContext::Impl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
};

EglContext::EglContext(const EglContextOptions& options) : impl_(std::make_unique<Impl>()) {
  SetSoftwareThreads(options.software_threads);
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!client) throw InputError("EGL has no client extensions (no EGL 1.5 / EGL_EXT_client)");
  auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!get_display) throw InputError("EGL lacks eglGetPlatformDisplayEXT");

  std::string platform_used;
  std::string tried;
  // 1. A hardware EGL device (a GPU driver such as NVIDIA's): not Mesa's software device.
  if (options.platform != "surfaceless" && HasExtension(client, "EGL_EXT_device_enumeration") &&
      HasExtension(client, "EGL_EXT_platform_device")) {
    auto query_devices =
        reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    auto query_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
        eglGetProcAddress("eglQueryDeviceStringEXT"));
    EGLDeviceEXT devices[16];
    EGLint count = 0;
    if (query_devices && query_string && query_devices(16, devices, &count)) {
      tried.append(" ").append(std::to_string(count)).append(" EGL device(s)");
      for (EGLint i = 0; i < count && impl_->display == EGL_NO_DISPLAY; ++i) {
        if (HasExtension(query_string(devices[i], EGL_EXTENSIONS), "EGL_MESA_device_software")) {
          tried.append(", device ").append(std::to_string(i)).append(" is Mesa's software one");
          continue;
        }
        EGLDisplay d = get_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        EGLint major = 0, minor = 0;
        if (d != EGL_NO_DISPLAY && eglInitialize(d, &major, &minor)) {
          impl_->display = d;
          platform_used = std::string("device ").append(std::to_string(i));
        } else {
          tried.append(", device ")
              .append(std::to_string(i))
              .append(": ")
              .append(EglErrorName(eglGetError()));
        }
      }
      tried += ";";
    }
  }
  // 2. Mesa's surfaceless platform.
  if (impl_->display == EGL_NO_DISPLAY && options.platform != "device") {
    if (!HasExtension(client, "EGL_MESA_platform_surfaceless")) {
      tried += " no EGL_MESA_platform_surfaceless (is libegl-mesa0 installed?);";
    } else {
      EGLDisplay d = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
      EGLint major = 0, minor = 0;
      if (d != EGL_NO_DISPLAY && eglInitialize(d, &major, &minor)) {
        impl_->display = d;
        platform_used = "surfaceless";
      } else {
        tried +=
            " surfaceless: " + EglErrorName(eglGetError()) + " (is libgl1-mesa-dri installed?);";
      }
    }
  }
  if (impl_->display == EGL_NO_DISPLAY) {
    throw InputError("no headless EGL display (platform " + options.platform + "):" + tried);
  }
  const char* display_ext = eglQueryString(impl_->display, EGL_EXTENSIONS);
  if (!HasExtension(display_ext, "EGL_KHR_surfaceless_context")) {
    throw InputError("EGL display (" + platform_used + ") lacks EGL_KHR_surfaceless_context");
  }
  if (!eglBindAPI(EGL_OPENGL_ES_API)) {
    throw InputError("EGL cannot bind OpenGL ES: " + EglErrorName(eglGetError()));
  }
  // Headless: no window or pbuffer surface is needed (EGL_SURFACE_TYPE defaults to windows).
  const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_SURFACE_TYPE,
                                   EGL_DONT_CARE, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  eglChooseConfig(impl_->display, config_attribs, &config, 1, &configs);
  if (configs == 0 && !HasExtension(display_ext, "EGL_KHR_no_config_context")) {
    throw InputError("EGL display (" + platform_used + ") has no OpenGL ES 3 config");
  }
  const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0,
                                    EGL_NONE};
  impl_->context = eglCreateContext(impl_->display, configs ? config : EGL_NO_CONFIG_KHR,
                                    EGL_NO_CONTEXT, context_attribs);
  if (impl_->context == EGL_NO_CONTEXT) {
    throw InputError("EGL could not create an OpenGL ES 3 context (" + platform_used +
                     "): " + EglErrorName(eglGetError()));
  }
  {
    Current current(this);
    if (!current.ok()) {
      throw InputError("EGL could not make its OpenGL ES 3 context current (" + platform_used +
                       ")");
    }
    const auto str = [](GLenum name) {
      const auto* s = reinterpret_cast<const char*>(glGetString(name));
      return std::string(s ? s : "?");
    };
    description_ = "EGL " + platform_used + ": " + str(GL_RENDERER) + " (" + str(GL_VERSION) + ")";
  }
}

EglContext::~EglContext() {
  if (impl_->context != EGL_NO_CONTEXT) eglDestroyContext(impl_->display, impl_->context);
  // The display stays initialised: EGL displays are per process and may be shared by other
  // renderers (eglTerminate would pull it from under them).
}

EglContext::Current::Current(EglContext* context) : context_(context) {
  was_current_ = eglGetCurrentContext() == context->impl_->context;
  if (was_current_) return;
  if (!eglMakeCurrent(context->impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE,
                      context->impl_->context)) {
    ok_ = false;
    was_current_ = true;  // nothing to release
    static std::once_flag reported;
    const std::string why = EglErrorName(eglGetError());
    std::call_once(reported, [&] {
      std::fprintf(stderr, "egoexo: EGL backend: eglMakeCurrent failed (%s): frames are black\n",
                   why.c_str());
    });
  }
}

EglContext::Current::~Current() {
  if (!was_current_) {
    eglMakeCurrent(context_->impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
}

}  // namespace egoexo::render_internal
