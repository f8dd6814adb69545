#include <EGL/egl.h>
#include <EGL/eglext.h>
// clang-format off
#include <GL/gl.h>
#include <GL/glext.h>
// clang-format on

#include <algorithm>
#include <string>
#include <vector>

#include "artrack/render/gl_context.hpp"
#include "gl_common.hpp"

namespace artrack::render {

namespace {

// Framebuffer-object entry points (GL 3.0), looked up through EGL.
struct FboFunctions {
  PFNGLGENFRAMEBUFFERSPROC gen_framebuffers = nullptr;
  PFNGLBINDFRAMEBUFFERPROC bind_framebuffer = nullptr;
  PFNGLGENRENDERBUFFERSPROC gen_renderbuffers = nullptr;
  PFNGLBINDRENDERBUFFERPROC bind_renderbuffer = nullptr;
  PFNGLRENDERBUFFERSTORAGEPROC renderbuffer_storage = nullptr;
  PFNGLFRAMEBUFFERRENDERBUFFERPROC framebuffer_renderbuffer = nullptr;
  PFNGLCHECKFRAMEBUFFERSTATUSPROC check_framebuffer_status = nullptr;
  PFNGLDELETEFRAMEBUFFERSPROC delete_framebuffers = nullptr;
  PFNGLDELETERENDERBUFFERSPROC delete_renderbuffers = nullptr;

  bool load() {
    gen_framebuffers =
        reinterpret_cast<PFNGLGENFRAMEBUFFERSPROC>(eglGetProcAddress("glGenFramebuffers"));
    bind_framebuffer =
        reinterpret_cast<PFNGLBINDFRAMEBUFFERPROC>(eglGetProcAddress("glBindFramebuffer"));
    gen_renderbuffers =
        reinterpret_cast<PFNGLGENRENDERBUFFERSPROC>(eglGetProcAddress("glGenRenderbuffers"));
    bind_renderbuffer =
        reinterpret_cast<PFNGLBINDRENDERBUFFERPROC>(eglGetProcAddress("glBindRenderbuffer"));
    renderbuffer_storage =
        reinterpret_cast<PFNGLRENDERBUFFERSTORAGEPROC>(eglGetProcAddress("glRenderbufferStorage"));
    framebuffer_renderbuffer = reinterpret_cast<PFNGLFRAMEBUFFERRENDERBUFFERPROC>(
        eglGetProcAddress("glFramebufferRenderbuffer"));
    check_framebuffer_status = reinterpret_cast<PFNGLCHECKFRAMEBUFFERSTATUSPROC>(
        eglGetProcAddress("glCheckFramebufferStatus"));
    delete_framebuffers =
        reinterpret_cast<PFNGLDELETEFRAMEBUFFERSPROC>(eglGetProcAddress("glDeleteFramebuffers"));
    delete_renderbuffers =
        reinterpret_cast<PFNGLDELETERENDERBUFFERSPROC>(eglGetProcAddress("glDeleteRenderbuffers"));
    return gen_framebuffers && bind_framebuffer && gen_renderbuffers && bind_renderbuffer &&
           renderbuffer_storage && framebuffer_renderbuffer && check_framebuffer_status &&
           delete_framebuffers && delete_renderbuffers;
  }
};

class EglContext final : public OffscreenContext {
 public:
  EglContext(EGLDisplay display, EGLContext context, int width, int height)
      : display_(display),
        context_(context),
        width_(width),
        height_(height),
        bottom_up_(static_cast<size_t>(width) * height * 4),
        buffer_(static_cast<size_t>(width) * height * 4),
        region_(width, height) {}
  ~EglContext() override {
    if (fbo_) {
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_);
      fn_.delete_framebuffers(1, &fbo_);
      const GLuint rbs[2] = {colour_, depth_};
      fn_.delete_renderbuffers(2, rbs);
    }
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    // The display is not terminated: the surfaceless EGL_DEFAULT_DISPLAY is one per process,
    // shared by every context of the process, and eglTerminate would invalidate the others
    // (two pipelines in one Python process). Left initialized until exit, it also keeps Mesa's
    // DRI driver loaded: unloading it made its still-referenced allocations look leaked to
    // LeakSanitizer.
  }

  bool init(std::string* error) {
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_)) {
      *error = "eglMakeCurrent (surfaceless) failed";
      return false;
    }
    if (!fn_.load()) {
      *error = "framebuffer objects are not available";
      return false;
    }
    fn_.gen_framebuffers(1, &fbo_);
    fn_.bind_framebuffer(GL_FRAMEBUFFER, fbo_);
    fn_.gen_renderbuffers(1, &colour_);
    fn_.bind_renderbuffer(GL_RENDERBUFFER, colour_);
    fn_.renderbuffer_storage(GL_RENDERBUFFER, GL_RGBA8, width_, height_);
    fn_.framebuffer_renderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_);
    fn_.gen_renderbuffers(1, &depth_);
    fn_.bind_renderbuffer(GL_RENDERBUFFER, depth_);
    fn_.renderbuffer_storage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width_, height_);
    fn_.framebuffer_renderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_);
    if (fn_.check_framebuffer_status(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      *error = "framebuffer object incomplete";
      return false;
    }
    return true;
  }

  bool make_current() override {
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_)) return false;
    fn_.bind_framebuffer(GL_FRAMEBUFFER, fbo_);
    return true;
  }
  void release_current() override {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
  const std::uint8_t* pixels() const override {
    glFinish();
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, bottom_up_.data());
    // glReadPixels reads bottom-up; the interface promises top-down rows.
    const size_t row = static_cast<size_t>(width_) * 4;
    for (int y = 0; y < height_; ++y)
      std::copy_n(bottom_up_.data() + (height_ - 1 - y) * row, row, buffer_.data() + y * row);
    return buffer_.data();
  }
  const std::uint8_t* pixels_within(const std::vector<cv::Rect>& regions) override {
    return region_.read(regions);
  }
  int width() const override { return width_; }
  int height() const override { return height_; }
  std::string renderer() const override { return detail::current_renderer(); }

 private:
  EGLDisplay display_;
  EGLContext context_;
  int width_, height_;
  FboFunctions fn_;
  GLuint fbo_ = 0, colour_ = 0, depth_ = 0;
  mutable std::vector<std::uint8_t> bottom_up_, buffer_;
  detail::RegionReadback region_;
};

}  // namespace

std::unique_ptr<OffscreenContext> create_egl_context(int width, int height, std::string* error) {
  auto fail = [&](const char* why) -> std::unique_ptr<OffscreenContext> {
    if (error) *error = why;
    return nullptr;
  };
  if (!detail::valid_render_size(width, height, error)) return nullptr;
  const auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!get_platform_display) return fail("EGL has no eglGetPlatformDisplayEXT");
  EGLDisplay display =
      get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (display == EGL_NO_DISPLAY)
    return fail("no EGL surfaceless display (EGL_MESA_platform_surfaceless)");
  if (!eglInitialize(display, nullptr, nullptr)) return fail("eglInitialize failed");
  if (!eglBindAPI(EGL_OPENGL_API)) return fail("EGL cannot bind desktop OpenGL");
  // Rendering goes to a framebuffer object, so no surface config is needed: a configless
  // context (EGL_KHR_no_config_context) where available, else any desktop-GL config.
  EGLConfig config = EGL_NO_CONFIG_KHR;
  const char* extensions = eglQueryString(display, EGL_EXTENSIONS);
  const bool configless =
      extensions &&
      (std::string(extensions).find("EGL_KHR_no_config_context") != std::string::npos ||
       std::string(extensions).find("EGL_MESA_configless_context") != std::string::npos);
  if (!configless) {
    const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLint count = 0;
    if (!eglChooseConfig(display, config_attributes, &config, 1, &count) || count < 1)
      return fail("no EGL config for desktop OpenGL");
  }
  const EGLint context_attributes[] = {EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                       EGL_CONTEXT_OPENGL_COMPATIBILITY_PROFILE_BIT, EGL_NONE};
  EGLContext context = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attributes);
  if (context == EGL_NO_CONTEXT) return fail("eglCreateContext (compatibility profile) failed");
  auto result = std::make_unique<EglContext>(display, context, width, height);
  std::string why;
  if (!result->init(&why)) {
    if (error) *error = why;
    return nullptr;
  }
  return result;
}

std::string_view to_string(GlBackend backend) {
  return backend == GlBackend::egl ? "egl" : "osmesa";
}

std::optional<GlBackend> gl_backend_from_string(std::string_view name) {
  if (name == "osmesa") return GlBackend::osmesa;
  if (name == "egl") return GlBackend::egl;
  return std::nullopt;
}

std::unique_ptr<OffscreenContext> create_context(GlBackend backend, int width, int height,
                                                 std::string* error) {
  return backend == GlBackend::egl ? create_egl_context(width, height, error)
                                   : create_osmesa_context(width, height, error);
}

}  // namespace artrack::render
