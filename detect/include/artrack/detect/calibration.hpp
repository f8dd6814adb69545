// Camera calibration files as OpenCV's calibration writes them (FileStorage YAML or XML:
// camera_matrix, distortion_coefficients, image_width, image_height).
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "artrack/core/camera.hpp"

namespace artrack::detect {

struct Calibration {
  Camera camera;
  int image_width = 0;
  int image_height = 0;
};

// The camera in OpenCV's form: the 3x3 K and the 1x5 distortion vector (k1 k2 p1 p2 k3).
cv::Mat camera_matrix(const Camera& camera);
cv::Mat distortion_vector(const Camera& camera);

// Nullopt and "path: field: reason" on failure.
// Largest image side accepted (16K): beyond it a frame is a mistake and its buffers gigabytes.
inline constexpr int kMaxImageSide = 16384;

// Reads an OpenCV calibration file; nullopt and "path: field: reason" for a missing or bad
// field (non-finite values, fx or fy <= 0, a lens model that cannot be inverted over the
// image, a size outside 1..kMaxImageSide).
std::optional<Calibration> load_calibration(const std::string& path, std::string* error);
// Writes the same fields (for `artrack synth`).
bool save_calibration(const std::string& path, const Calibration& calibration, std::string* error);

}  // namespace artrack::detect
