// What the two offscreen backends share (internal to render/).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace artrack::render::detail {

// GL_RENDERER of the current context ("llvmpipe (LLVM 15.0.6, 256 bits)").
std::string current_renderer();
// Sizes a context may have; false and a reason otherwise.
bool valid_render_size(int width, int height, std::string* error);

// OffscreenContext::pixels_within for the current context's bound framebuffer (GL rows run up
// from the bottom; the canvas's down from the top): one glReadPixels of the rectangle, its rows
// flipped into a canvas-sized buffer whose last rectangle is cleared first.
class RegionReadback {
 public:
  RegionReadback(int width, int height);
  const std::uint8_t* read(int x, int y, int w, int h);

 private:
  int width_, height_;
  std::vector<std::uint8_t> canvas_, rows_;
  int last_x_ = 0, last_y_ = 0, last_w_ = 0, last_h_ = 0;
};

}  // namespace artrack::render::detail
