// Pinhole camera with OpenCV's five distortion coefficients (k1, k2, p1, p2, k3).
//
// Conventions (docs/DESIGN.md): camera frame x right, y down, z forward; pixel centres at integer
// coordinates; u = fx * x / z + cx, v = fy * y / z + cy for an undistorted camera.
// "Normalized" image coordinates are (x / z, y / z): what every core solver takes.
#pragma once

#include <array>
#include <string>

#include "artrack/core/types.hpp"

namespace artrack {

struct Camera {
  double fx = 1.0, fy = 1.0, cx = 0.0, cy = 0.0;
  std::array<double, 5> dist{0, 0, 0, 0, 0};  // k1 k2 p1 p2 k3, OpenCV order

  // False (and a reason naming the field) for non-finite values or a focal length <= 0.
  bool is_valid(std::string* why = nullptr) const;
  bool has_distortion() const;

  // Pixel of a normalized, undistorted coordinate (applies the distortion model).
  Vec2 pixel_from_normalized(const Vec2& normalized) const;
  // d(pixel)/d(normalized) at a normalized, undistorted coordinate: fx, fy times the
  // distortion model's Jacobian (what maps an image error in normalized units into pixels).
  Eigen::Matrix2d pixel_jacobian(const Vec2& normalized) const;
  // Pixel of a camera-frame point; the caller checks z > 0.
  Vec2 project(const Vec3& point_in_cam) const;
  // Inverse of pixel_from_normalized by fixed-point iteration, as cv::undistortPoints does,
  // run until the correction is below 1e-12 or 20 iterations.
  Vec2 normalized_from_pixel(const Vec2& pixel) const;
  // An image length (a noise level, a gate) in normalized units: pixels over the geometric mean
  // focal length.
  double normalized_length(double pixels) const;
};

}  // namespace artrack
