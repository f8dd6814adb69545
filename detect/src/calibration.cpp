#include "artrack/detect/calibration.hpp"

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>

namespace artrack::detect {

cv::Mat camera_matrix(const Camera& camera) {
  return (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
}

cv::Mat distortion_vector(const Camera& camera) {
  cv::Mat d(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) d.at<double>(i) = camera.dist[i];
  return d;
}

std::optional<Calibration> load_calibration(const std::string& path, std::string* error) {
  auto fail = [&](const std::string& field, const std::string& why) -> std::optional<Calibration> {
    if (error) *error = path + ": " + (field.empty() ? "" : field + ": ") + why;
    return std::nullopt;
  };
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return fail("", "no such file");
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) return fail("", "not an OpenCV YAML/XML file");
  } catch (const cv::Exception& e) {
    return fail("", std::string("cannot parse: ") + e.what());
  }
  Calibration c;
  cv::Mat k, d;
  try {
    fs["camera_matrix"] >> k;
    fs["distortion_coefficients"] >> d;
  } catch (const cv::Exception&) {
    return fail("camera_matrix", "not a matrix");
  }
  if (k.empty()) return fail("camera_matrix", "is missing");
  if (k.rows != 3 || k.cols != 3) return fail("camera_matrix", "must be 3x3");
  k.convertTo(k, CV_64F);
  c.camera.fx = k.at<double>(0, 0);
  c.camera.fy = k.at<double>(1, 1);
  c.camera.cx = k.at<double>(0, 2);
  c.camera.cy = k.at<double>(1, 2);
  if (!d.empty()) {
    d.convertTo(d, CV_64F);
    d = d.reshape(1, 1);
    if (d.cols > 5 && cv::countNonZero(d.colRange(5, d.cols)) > 0)
      return fail("distortion_coefficients",
                  "only the 5-coefficient model (k1 k2 p1 p2 k3) is supported");
    for (int i = 0; i < std::min(5, d.cols); ++i) c.camera.dist[i] = d.at<double>(0, i);
  }
  std::string why;
  if (!c.camera.is_valid(&why)) return fail("camera_matrix", why);
  const cv::FileNode w = fs["image_width"], h = fs["image_height"];
  if (w.empty() || !w.isInt()) return fail("image_width", "is missing or not an integer");
  if (h.empty() || !h.isInt()) return fail("image_height", "is missing or not an integer");
  c.image_width = static_cast<int>(w);
  c.image_height = static_cast<int>(h);
  if (c.image_width <= 0 || c.image_height <= 0) return fail("image_width", "must be > 0");
  return c;
}

bool save_calibration(const std::string& path, const Calibration& c, std::string* error) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) {
      if (error) *error = path + ": cannot write";
      return false;
    }
    fs << "image_width" << c.image_width << "image_height" << c.image_height;
    fs << "camera_matrix" << camera_matrix(c.camera);
    const cv::Mat d = distortion_vector(c.camera).reshape(1, 5);
    fs << "distortion_coefficients" << d;
  } catch (const cv::Exception& e) {
    if (error) *error = path + ": " + e.what();
    return false;
  }
  return true;
}

}  // namespace artrack::detect
