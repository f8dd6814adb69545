#include "artrack/render/composite.hpp"

#include <algorithm>

namespace artrack::render {

void composite(cv::Mat& frame_bgr, const std::uint8_t* overlay_rgba) {
  composite(frame_bgr, overlay_rgba, cv::Rect(0, 0, frame_bgr.cols, frame_bgr.rows));
}

void composite(cv::Mat& frame_bgr, const std::uint8_t* overlay_rgba, const cv::Rect& region) {
  CV_Assert(frame_bgr.type() == CV_8UC3);
  const int w = frame_bgr.cols;
  const cv::Rect r = region & cv::Rect(0, 0, frame_bgr.cols, frame_bgr.rows);
  for (int y = r.y; y < r.y + r.height; ++y) {
    std::uint8_t* dst = frame_bgr.ptr<std::uint8_t>(y) + static_cast<size_t>(r.x) * 3;
    const std::uint8_t* src =
        overlay_rgba + (static_cast<size_t>(y) * w + static_cast<size_t>(r.x)) * 4;
    for (int x = 0; x < r.width; ++x, dst += 3, src += 4) {
      const unsigned a = src[3];
      if (a == 0) continue;  // most of the frame: nothing drawn
      const unsigned keep = 255 - a;
      // Premultiplied source: out = src + (1 - a) dst, rounded.
      dst[0] = static_cast<std::uint8_t>(std::min(255u, src[2] + (dst[0] * keep + 127) / 255));
      dst[1] = static_cast<std::uint8_t>(std::min(255u, src[1] + (dst[1] * keep + 127) / 255));
      dst[2] = static_cast<std::uint8_t>(std::min(255u, src[0] + (dst[2] * keep + 127) / 255));
    }
  }
}

}  // namespace artrack::render
