#include "artrack/render/gl_context.hpp"

#include "gl_common.hpp"

#include <GL/osmesa.h>
// clang-format off
#include <GL/gl.h>
// clang-format on

#include <vector>

namespace artrack::render {

namespace {

class OsmesaContext final : public OffscreenContext {
 public:
  OsmesaContext(OSMesaContext context, int width, int height)
      : context_(context),
        width_(width),
        height_(height),
        buffer_(static_cast<size_t>(width) * height * 4) {}
  ~OsmesaContext() override { OSMesaDestroyContext(context_); }

  bool make_current() override {
    if (!OSMesaMakeCurrent(context_, buffer_.data(), GL_UNSIGNED_BYTE, width_, height_))
      return false;
    // Rows top-down in our buffer: no flip after rendering (OSMesa's default is y up).
    OSMesaPixelStore(OSMESA_Y_UP, 0);
    return true;
  }
  const std::uint8_t* pixels() const override {
    glFinish();
    return buffer_.data();
  }
  int width() const override { return width_; }
  int height() const override { return height_; }
  std::string renderer() const override { return detail::current_renderer(); }

 private:
  OSMesaContext context_;
  int width_, height_;
  std::vector<std::uint8_t> buffer_;
};

}  // namespace

namespace detail {

std::string current_renderer() {
  const auto* text = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return text ? text : "unknown";
}

bool valid_render_size(int width, int height, std::string* error) {
  if (width > 0 && height > 0 && width <= 16384 && height <= 16384) return true;
  if (error) *error = "invalid render size";
  return false;
}

}  // namespace detail

std::unique_ptr<OffscreenContext> create_osmesa_context(int width, int height, std::string* error) {
  if (!detail::valid_render_size(width, height, error)) return nullptr;
  const int attributes[] = {OSMESA_FORMAT,
                            OSMESA_RGBA,
                            OSMESA_DEPTH_BITS,
                            24,
                            OSMESA_STENCIL_BITS,
                            0,
                            OSMESA_ACCUM_BITS,
                            0,
                            OSMESA_PROFILE,
                            OSMESA_COMPAT_PROFILE,
                            0};
  OSMesaContext context = OSMesaCreateContextAttribs(attributes, nullptr);
  if (!context) {
    if (error) *error = "OSMesaCreateContextAttribs failed";
    return nullptr;
  }
  auto result = std::make_unique<OsmesaContext>(context, width, height);
  if (!result->make_current()) {
    if (error) *error = "OSMesaMakeCurrent failed";
    return nullptr;
  }
  return result;
}

}  // namespace artrack::render
