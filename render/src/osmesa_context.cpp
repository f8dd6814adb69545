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
  void release_current() override { OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0); }
  const std::uint8_t* pixels() const override {
    glFinish();
    return buffer_.data();
  }
  // glReadPixels waits for the drawing; no glFinish, so OSMesa's whole-canvas copy into
  // buffer_ does not run.
  const std::uint8_t* pixels_within(const std::vector<cv::Rect>& regions) override {
    return region_.read(regions);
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

const std::uint8_t* RegionReadback::read(const std::vector<cv::Rect>& regions) {
  const size_t row = static_cast<size_t>(width_) * 4;
  for (const cv::Rect& r : last_)
    for (int k = 0; k < r.height; ++k)
      std::fill_n(canvas_.data() + static_cast<size_t>(r.y + k) * row + static_cast<size_t>(r.x) * 4,
                  static_cast<size_t>(r.width) * 4, std::uint8_t{0});
  last_.clear();
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  for (const cv::Rect& region : regions) {
    const cv::Rect r = region & cv::Rect(0, 0, width_, height_);
    if (r.empty()) continue;
    last_.push_back(r);
    const size_t span = static_cast<size_t>(r.width) * 4;
    rows_.resize(span * static_cast<size_t>(r.height));
    glReadPixels(r.x, height_ - r.y - r.height, r.width, r.height, GL_RGBA, GL_UNSIGNED_BYTE,
                 rows_.data());
    for (int k = 0; k < r.height; ++k)
      std::copy_n(rows_.data() + static_cast<size_t>(r.height - 1 - k) * span, span,
                  canvas_.data() + static_cast<size_t>(r.y + k) * row + static_cast<size_t>(r.x) * 4);
  }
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
