#include "artrack/core/camera.hpp"

#include <cmath>

namespace artrack {

bool Camera::is_valid(std::string* why) const {
  auto fail = [&](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (!std::isfinite(fx)) return fail("fx is not a finite number");
  if (!std::isfinite(fy)) return fail("fy is not a finite number");
  if (!(fx > 0)) return fail("fx must be > 0");
  if (!(fy > 0)) return fail("fy must be > 0");
  if (!std::isfinite(cx)) return fail("cx is not a finite number");
  if (!std::isfinite(cy)) return fail("cy is not a finite number");
  for (double d : dist)
    if (!std::isfinite(d)) return fail("dist has a non-finite coefficient");
  return true;
}

bool Camera::has_distortion() const {
  for (double d : dist)
    if (d != 0.0) return true;
  return false;
}

namespace {
// OpenCV's radial-tangential model (k1 k2 p1 p2 k3).
Vec2 distort(const std::array<double, 5>& d, const Vec2& p) {
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  return {x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x),
          y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y};
}
}  // namespace

Vec2 Camera::pixel_from_normalized(const Vec2& normalized) const {
  const Vec2 p = has_distortion() ? distort(dist, normalized) : normalized;
  return {fx * p.x() + cx, fy * p.y() + cy};
}

Eigen::Matrix2d Camera::pixel_jacobian(const Vec2& normalized) const {
  Eigen::Matrix2d j = Eigen::Matrix2d::Identity();
  if (has_distortion()) {
    // The derivatives of distort() above, term by term.
    const auto& d = dist;
    const double x = normalized.x(), y = normalized.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
    const double dradial = d[0] + r2 * (2 * d[1] + 3 * r2 * d[4]);  // d radial / d r2
    j(0, 0) = radial + 2 * x * x * dradial + 2 * d[2] * y + 6 * d[3] * x;
    j(0, 1) = 2 * x * y * dradial + 2 * d[2] * x + 2 * d[3] * y;
    j(1, 0) = 2 * x * y * dradial + 2 * d[2] * x + 2 * d[3] * y;
    j(1, 1) = radial + 2 * y * y * dradial + 6 * d[2] * y + 2 * d[3] * x;
  }
  j.row(0) *= fx;
  j.row(1) *= fy;
  return j;
}

Vec2 Camera::project(const Vec3& point_in_cam) const {
  return pixel_from_normalized(point_in_cam.head<2>() / point_in_cam.z());
}

double Camera::normalized_length(double pixels) const { return pixels / std::sqrt(fx * fy); }

Vec2 Camera::normalized_from_pixel(const Vec2& pixel) const {
  const Vec2 distorted{(pixel.x() - cx) / fx, (pixel.y() - cy) / fy};
  if (!has_distortion()) return distorted;
  // Fixed-point iteration x <- (x_d - tangential(x)) / radial(x), as cv::undistortPoints.
  Vec2 p = distorted;
  const auto& d = dist;
  for (int it = 0; it < 20; ++it) {
    const double x = p.x(), y = p.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
    const double dx = 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
    const double dy = d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
    const Vec2 next{(distorted.x() - dx) / radial, (distorted.y() - dy) / radial};
    const double step = (next - p).norm();
    p = next;
    if (step < 1e-12) break;
  }
  return p;
}

}  // namespace artrack
