// The offscreen GL context, owned by one small class so that another backend (EGL
// surfaceless; OSMesa is gone from Mesa 25) can replace it without touching drawing code.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core/types.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace artrack::render {

class OffscreenContext {
 public:
  virtual ~OffscreenContext() = default;
  // Makes the context current on the calling thread (a context is used by one thread at a time).
  virtual bool make_current() = 0;
  // Makes no context current on the calling thread, so that another thread may take this one
  // (a context is set up and warmed on a thread of its own while the inputs load, then used
  // on the render stage's thread).
  virtual void release_current() = 0;
  // RGBA8 pixels of the last frame, rows top-down (row 0 is the image's top row), width*4 bytes
  // per row. Valid until the next draw.
  virtual const std::uint8_t* pixels() const = 0;
  // The same canvas, read back only within the rectangles (canvas pixels, rows top-down,
  // clipped to the canvas): the caller vouches that the rest of the canvas is transparent
  // (cleared, nothing drawn there since), and the buffer is transparent there too (what
  // earlier calls read outside the rectangles is cleared). OSMesa copies its whole canvas
  // at glFinish (0.7 ms a frame at 720p with a distorting lens's margins); an overlay covers a
  // fraction of it. Valid until the next call.
  virtual const std::uint8_t* pixels_within(const std::vector<cv::Rect>& regions) = 0;
  virtual int width() const = 0;
  virtual int height() const = 0;
  // GL_RENDERER, for timing reports ("llvmpipe (LLVM 15.0.6, 256 bits)").
  virtual std::string renderer() const = 0;
};

// An OSMesa context rendering into its own RGBA buffer, compatibility profile. Null (and a
// reason) if OSMesa cannot create one.
std::unique_ptr<OffscreenContext> create_osmesa_context(int width, int height, std::string* error);

// An EGL context on Mesa's surfaceless platform (EGL_MESA_platform_surfaceless), desktop GL
// compatibility profile, rendering into a framebuffer object read back with glReadPixels.
// OSMesa is gone from newer Mesa (25.x); this is its replacement. Null and a reason if EGL or
// the surfaceless platform is missing.
std::unique_ptr<OffscreenContext> create_egl_context(int width, int height, std::string* error);

// The offscreen GL a run renders with: OSMesa, or EGL on the surfaceless platform.
enum class GlBackend { osmesa, egl };
// "osmesa" or "egl" (the CLI's --gl-backend, the Python module's gl_backend, timing.json).
std::string_view to_string(GlBackend backend);
// The inverse of to_string: nullopt for any other name.
std::optional<GlBackend> gl_backend_from_string(std::string_view name);
std::unique_ptr<OffscreenContext> create_context(GlBackend backend, int width, int height,
                                                 std::string* error);

}  // namespace artrack::render
