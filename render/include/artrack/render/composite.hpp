// Alpha compositing of the rendered overlay onto a camera frame.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>

namespace artrack::render {

// frame (8-bit BGR) <- overlay + (1 - alpha) * frame, with `overlay_rgba` premultiplied RGBA of
// the frame's size, rows top-down.
void composite(cv::Mat& frame_bgr, const std::uint8_t* overlay_rgba);
// The same over `region` of the frame only (the overlay is transparent outside it).
void composite(cv::Mat& frame_bgr, const std::uint8_t* overlay_rgba, const cv::Rect& region);

}  // namespace artrack::render
