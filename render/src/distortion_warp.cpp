#include "artrack/render/distortion_warp.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace artrack::render {

DistortionWarp::DistortionWarp(const Camera& camera, int width, int height)
    : camera_(camera), width_(width), height_(height) {
  render_camera_ = camera;
  render_camera_.dist = {0, 0, 0, 0, 0};
  render_width_ = width;
  render_height_ = height;
  identity_ = !camera.has_distortion();
  if (identity_) return;
  cv::Mat map_x(height, width, CV_32F), map_y(height, width, CV_32F);
  double min_x = 0, min_y = 0, max_x = width - 1, max_y = height - 1;
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const Vec2 n = camera.normalized_from_pixel(Vec2(u, v));
      const double px = camera.fx * n.x() + camera.cx, py = camera.fy * n.y() + camera.cy;
      map_x.at<float>(v, u) = static_cast<float>(px);
      map_y.at<float>(v, u) = static_cast<float>(py);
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
  map_x += static_cast<float>(left);
  map_y += static_cast<float>(top);
  cv::convertMaps(map_x, map_y, map_xy_, map_frac_, CV_16SC2);
}

cv::Rect DistortionWarp::output_region(const cv::Rect& canvas_region) const {
  const cv::Rect frame(0, 0, width_, height_);
  if (canvas_region.empty()) return {};
  if (identity_) return canvas_region & frame;
  // The region's boundary, canvas pixel -> normalized (pinhole) -> raw pixel (distorted).
  constexpr int kSamples = 64;  // per side
  double x0 = width_, y0 = height_, x1 = -1, y1 = -1;
  const double left = canvas_region.x - 1, top = canvas_region.y - 1;
  const double right = canvas_region.x + canvas_region.width, bottom = canvas_region.y + canvas_region.height;
  for (int side = 0; side < 4; ++side)
    for (int k = 0; k <= kSamples; ++k) {
      const double s = static_cast<double>(k) / kSamples;
      const double u = side == 0 ? left + s * (right - left) : side == 1 ? right
                     : side == 2 ? right - s * (right - left) : left;
      const double v = side == 0 ? top : side == 1 ? top + s * (bottom - top)
                     : side == 2 ? bottom : bottom - s * (bottom - top);
      const Vec2 n((u - render_camera_.cx) / render_camera_.fx,
                   (v - render_camera_.cy) / render_camera_.fy);
      const Vec2 px = camera_.pixel_from_normalized(n);
      x0 = std::min(x0, px.x());
      y0 = std::min(y0, px.y());
      x1 = std::max(x1, px.x());
      y1 = std::max(y1, px.y());
    }
  const int l = static_cast<int>(std::floor(x0)) - 2, t = static_cast<int>(std::floor(y0)) - 2;
  const int r = static_cast<int>(std::ceil(x1)) + 3, b = static_cast<int>(std::ceil(y1)) + 3;
  return cv::Rect(l, t, std::max(0, r - l), std::max(0, b - t)) & frame;
}

void DistortionWarp::apply(const std::uint8_t* rendered_rgba, cv::Mat& warped_rgba) const {
  const cv::Mat canvas(render_height_, render_width_, CV_8UC4,
                       const_cast<std::uint8_t*>(rendered_rgba));
  if (identity_) {
    canvas.copyTo(warped_rgba);
    return;
  }
  // Premultiplied colours interpolate correctly (no dark fringes at the overlay's edges).
  cv::remap(canvas, warped_rgba, map_xy_, map_frac_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(0, 0, 0, 0));
}

void DistortionWarp::apply(const std::uint8_t* rendered_rgba, cv::Mat& warped_rgba,
                           const cv::Rect& region) const {
  warped_rgba.create(height_, width_, CV_8UC4);
  const cv::Rect r = region & cv::Rect(0, 0, width_, height_);
  if (r.empty()) return;
  const cv::Mat canvas(render_height_, render_width_, CV_8UC4,
                       const_cast<std::uint8_t*>(rendered_rgba));
  cv::Mat out = warped_rgba(r);
  if (identity_) {
    canvas(r).copyTo(out);
    return;
  }
  cv::remap(canvas, out, map_xy_(r), map_frac_(r), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(0, 0, 0, 0));
}

}  // namespace artrack::render
