#include "artrack/render/gl_context.hpp"

#include "gl_common.hpp"

#include <GL/osmesa.h>
// clang-format off
#include <GL/gl.h>
// clang-format on

#include <algorithm>
#include <vector>

namespace artrack::render {

namespace {

class OsmesaContext final : public OffscreenContext {
 public:
  OsmesaContext(OSMesaContext context, int width, int height)
      : context_(context),
        width_(width),
        height_(height),
        buffer_(static_cast<size_t>(width) * height * 4),
        region_(width, height) {}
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
  // glReadPixels waits for the drawing; no glFinish, so OSMesa's whole-canvas copy into
  // buffer_ does not run.
  const std::uint8_t* pixels_within(int x, int y, int w, int h) override {
    return region_.read(x, y, w, h);
  }
  int width() const override { return width_; }
  int height() const override { return height_; }
  std::string renderer() const override { return detail::current_renderer(); }

 private:
  OSMesaContext context_;
  int width_, height_;
  std::vector<std::uint8_t> buffer_;
  detail::RegionReadback region_;
};

}  // namespace

namespace detail {

std::string current_renderer() {
  const auto* text = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return text ? text : "unknown";
}

RegionReadback::RegionReadback(int width, int height)
    : width_(width), height_(height), canvas_(static_cast<size_t>(width) * height * 4, 0) {}

const std::uint8_t* RegionReadback::read(int x, int y, int w, int h) {
  const size_t row = static_cast<size_t>(width_) * 4;
  for (int k = 0; k < last_h_; ++k)
    std::fill_n(canvas_.data() + static_cast<size_t>(last_y_ + k) * row + static_cast<size_t>(last_x_) * 4,
                static_cast<size_t>(last_w_) * 4, std::uint8_t{0});
  const int x0 = std::clamp(x, 0, width_), y0 = std::clamp(y, 0, height_);
  const int x1 = std::clamp(x + std::max(w, 0), 0, width_), y1 = std::clamp(y + std::max(h, 0), 0, height_);
  last_x_ = x0;
  last_y_ = y0;
  last_w_ = x1 - x0;
  last_h_ = y1 - y0;
  if (last_w_ <= 0 || last_h_ <= 0) {
    last_w_ = last_h_ = 0;
    return canvas_.data();
  }
  const size_t span = static_cast<size_t>(last_w_) * 4;
  rows_.resize(span * static_cast<size_t>(last_h_));
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(x0, height_ - y1, last_w_, last_h_, GL_RGBA, GL_UNSIGNED_BYTE, rows_.data());
  for (int k = 0; k < last_h_; ++k)
    std::copy_n(rows_.data() + static_cast<size_t>(last_h_ - 1 - k) * span, span,
                canvas_.data() + static_cast<size_t>(y0 + k) * row + static_cast<size_t>(x0) * 4);
  return canvas_.data();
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
