#include "artrack/render/distortion_warp.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace artrack::render {

DistortionWarp::DistortionWarp(const Camera& camera, int width, int height) {
  render_camera_ = camera;
  render_camera_.dist = {0, 0, 0, 0, 0};
  render_width_ = width;
  render_height_ = height;
  identity_ = !camera.has_distortion();
  if (identity_) return;
  map_x_.create(height, width, CV_32F);
  map_y_.create(height, width, CV_32F);
  double min_x = 0, min_y = 0, max_x = width - 1, max_y = height - 1;
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const Vec2 n = camera.normalized_from_pixel(Vec2(u, v));
      const double px = camera.fx * n.x() + camera.cx, py = camera.fy * n.y() + camera.cy;
      map_x_.at<float>(v, u) = static_cast<float>(px);
      map_y_.at<float>(v, u) = static_cast<float>(py);
      min_x = std::min(min_x, px);
      min_y = std::min(min_y, py);
      max_x = std::max(max_x, px);
      max_y = std::max(max_y, py);
    }
  // Canvas covering every sampled pinhole pixel, plus one for bilinear interpolation.
  const int left = static_cast<int>(std::ceil(-min_x)) + 1,
            top = static_cast<int>(std::ceil(-min_y)) + 1;
  const int right = static_cast<int>(std::ceil(max_x - (width - 1))) + 1;
  const int bottom = static_cast<int>(std::ceil(max_y - (height - 1))) + 1;
  render_width_ = width + left + right;
  render_height_ = height + top + bottom;
  render_camera_.cx += left;
  render_camera_.cy += top;
  map_x_ += static_cast<float>(left);
  map_y_ += static_cast<float>(top);
}

void DistortionWarp::apply(const std::uint8_t* rendered_rgba, cv::Mat& warped_rgba) const {
  const cv::Mat canvas(render_height_, render_width_, CV_8UC4,
                       const_cast<std::uint8_t*>(rendered_rgba));
  if (identity_) {
    canvas.copyTo(warped_rgba);
    return;
  }
  // Premultiplied colours interpolate correctly (no dark fringes at the overlay's edges).
  cv::remap(canvas, warped_rgba, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(0, 0, 0, 0));
}

}  // namespace artrack::render
