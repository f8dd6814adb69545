// Alpha compositing of the rendered overlay onto a camera frame.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>

namespace artrack::render {

// frame (8-bit BGR) <- overlay + (1 - alpha) * frame, with `overlay_rgba` premultiplied RGBA of
// the frame's size, rows top-down.
void composite(cv::Mat& frame_bgr, const std::uint8_t* overlay_rgba);

}  // namespace artrack::render
