#include "artrack/render/distortion_warp.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace artrack::render {

namespace {

// The normalized point that the lens (OpenCV's k1 k2 p1 p2 k3 model, Camera::dist) maps to
// `pixel`, by Newton's method on distort(p) = the pixel's normalized position, from `start`;
// Camera::normalized_from_pixel where Newton does not settle.
Vec2 undistorted_from(const Camera& c, const Vec2& pixel, Vec2 p) {
  const double tx = (pixel.x() - c.cx) / c.fx, ty = (pixel.y() - c.cy) / c.fy;
  const double k1 = c.dist[0], k2 = c.dist[1], p1 = c.dist[2], p2 = c.dist[3], k3 = c.dist[4];
  double x = p.x(), y = p.y();
  for (int it = 0; it < 8; ++it) {
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial = k1 + r2 * (2 * k2 + 3 * r2 * k3);  // d radial / d r2
    const double fx = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) - tx;
    const double fy = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - ty;
    const double a = radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x;
    const double b = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;  // both off-diagonals
    const double e = radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x;
    const double det = a * e - b * b;
    if (!(std::abs(det) > 1e-12)) break;
    const double inv = 1 / det;
    const double sx = (e * fx - b * fy) * inv, sy = (a * fy - b * fx) * inv;
    x -= sx;
    y -= sy;
    // Newton's error after a step of s is about s^2 (the lens's second derivative is O(1)).
    if (sx * sx + sy * sy < 1e-18) return Vec2(x, y);
  }
  return c.normalized_from_pixel(pixel);
}

}  // namespace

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
  // Each pixel undistorted by Newton's method, started from the two rows above it extrapolated
  // (off by their second difference, ~1e-6: one step lands, the next confirms), the first two
  // rows from Camera::normalized_from_pixel. Where that fixed-point iteration from the
  // distorted point takes up to 20 steps near a strong lens's corners (the maps took 150-190 ms
  // at 720p, on the draw thread before its first frame), this takes two; and the pixels of a
  // row do not wait on each other (the start comes from above, not from the left), so the
  // processor overlaps them.
  std::vector<Vec2> up1(static_cast<size_t>(width)), up2(static_cast<size_t>(width));
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const size_t i = static_cast<size_t>(u);
      const Vec2 n = v < 2 ? camera.normalized_from_pixel(Vec2(u, v))
                           : undistorted_from(camera, Vec2(u, v), 2 * up1[i] - up2[i]);
      up2[i] = up1[i];
      up1[i] = n;
      const double px = camera.fx * n.x() + camera.cx, py = camera.fy * n.y() + camera.cy;
      map_x.at<float>(v, u) = static_cast<float>(px);
      map_y.at<float>(v, u) = static_cast<float>(py);
      min_x = std::min(min_x, px);
      min_y = std::min(min_y, py);
      max_x = std::max(max_x, px);
      max_y = std::max(max_y, py);
    }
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
