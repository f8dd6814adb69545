// What the two offscreen backends share (internal to render/).
#pragma once

#include <cstdint>
#include <opencv2/core/types.hpp>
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
  const std::uint8_t* read(const std::vector<cv::Rect>& regions);

 private:
  int width_, height_;
  std::vector<std::uint8_t> canvas_, rows_;
  std::vector<cv::Rect> last_;  // what the last call read (cleared by the next)
};

}  // namespace artrack::render::detail
