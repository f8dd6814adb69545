#include "artrack/detect/calibration.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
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

namespace {

// The 5-coefficient model maps an undistorted radius r to r (1 + k1 r^2 + k2 r^4 + k3 r^6)
// (plus the small tangential terms): it can be inverted over the image only while that is
// increasing out to the image's corners. Those corners' undistorted radius is not known before
// inverting, so the radius is walked outwards until the distorted one passes the farthest
// corner; the walk fails if the function turns back first (k1 = -5 does at r = 0.26).
bool distortion_invertible(const Calibration& c) {
  const Camera& cam = c.camera;
  double corner_radius = 0;  // farthest image corner, distorted normalized radius
  for (double u : {-0.5, c.image_width - 0.5})
    for (double v : {-0.5, c.image_height - 0.5})
      corner_radius = std::max(corner_radius, std::hypot((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy));
  const auto radial = [&](double r) {
    const double r2 = r * r;
    return r * (1 + cam.dist[0] * r2 + cam.dist[1] * r2 * r2 + cam.dist[4] * r2 * r2 * r2);
  };
  double last = 0;
  for (double r = 1e-3; r < 100; r *= 1.01) {
    const double value = radial(r);
    if (!(value > last)) return false;
    if (value > corner_radius * 1.05) return true;
    last = value;
  }
  return false;
}

}  // namespace

namespace {

std::optional<Calibration> read_calibration(const std::string& path, std::string* error) {
  auto fail = [&](const std::string& field, const std::string& why) -> std::optional<Calibration> {
    if (error) *error = path + ": " + (field.empty() ? "" : field + ": ") + why;
    return std::nullopt;
  };
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return fail("", "no such file");
  // A calibration is a small text file. Anything else is refused before OpenCV's parser sees
  // it: under fuzzing that parser threw std::length_error on NUL bytes and allocated for
  // garbage counts.
  {
    const auto size = std::filesystem::file_size(path, ec);
    if (ec || size > (1u << 20)) return fail("", "not a calibration file (larger than 1 MiB)");
    std::ifstream in(path, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (unsigned char ch : text)
      if (ch < 0x20 && ch != '\n' && ch != '\r' && ch != '\t')
        return fail("", "not a text file (control or NUL bytes)");
  }
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) return fail("", "not an OpenCV YAML/XML file");
  } catch (const std::exception& e) {  // cv::Exception, and the std:: ones OpenCV lets through
    return fail("", std::string("cannot parse: ") + e.what());
  }
  Calibration c;
  cv::Mat k, d;
  // The matrices' headers are checked before OpenCV reads them: FileStorage takes "rows: s"
  // for a huge count and allocates for it (48 GB, found by the calibration fuzzer).
  for (const char* name : {"camera_matrix", "distortion_coefficients"}) {
    const cv::FileNode node = fs[name];
    if (node.empty()) continue;
    const cv::FileNode rows = node["rows"], cols = node["cols"], data = node["data"];
    if (!node.isMap() || !rows.isInt() || !cols.isInt() || !data.isSeq())
      return fail(name, "must be an opencv-matrix (rows, cols, dt, data)");
    const int r = static_cast<int>(rows), cl = static_cast<int>(cols);
    if (r < 1 || r > 16 || cl < 1 || cl > 16 || data.size() != static_cast<size_t>(r) * cl)
      return fail(name, "rows and cols must be 1..16 and data hold rows x cols numbers");
  }
  try {
    fs["camera_matrix"] >> k;
  } catch (const std::exception&) {
    return fail("camera_matrix", "not a matrix");
  }
  try {
    fs["distortion_coefficients"] >> d;
  } catch (const std::exception&) {
    return fail("distortion_coefficients", "not a matrix");
  }
  if (k.empty()) return fail("camera_matrix", "is missing");
  if (k.rows != 3 || k.cols != 3) return fail("camera_matrix", "must be 3x3");
  if (k.channels() != 1) return fail("camera_matrix", "must be a matrix of numbers");
  k.convertTo(k, CV_64F);
  for (int i = 0; i < 9; ++i)
    if (!std::isfinite(k.at<double>(i / 3, i % 3)))
      return fail("camera_matrix", "must hold finite numbers");
  c.camera.fx = k.at<double>(0, 0);
  c.camera.fy = k.at<double>(1, 1);
  c.camera.cx = k.at<double>(0, 2);
  c.camera.cy = k.at<double>(1, 2);
  if (!d.empty()) {
    if (d.channels() != 1) return fail("distortion_coefficients", "must be a matrix of numbers");
    d.convertTo(d, CV_64F);
    d = d.reshape(1, 1);
    if (d.cols > 5 && cv::countNonZero(d.colRange(5, d.cols)) > 0)
      return fail("distortion_coefficients",
                  "only the 5-coefficient model (k1 k2 p1 p2 k3) is supported");
    for (int i = 0; i < std::min(5, d.cols); ++i) {
      c.camera.dist[i] = d.at<double>(0, i);
      if (!std::isfinite(c.camera.dist[i]))
        return fail("distortion_coefficients", "must hold finite numbers");
    }
  }
  std::string why;
  if (!(c.camera.fx > 0) || !(c.camera.fy > 0))
    return fail("camera_matrix", "fx and fy (entries (0,0) and (1,1)) must be > 0");
  if (!c.camera.is_valid(&why)) return fail("camera_matrix", why);
  const cv::FileNode w = fs["image_width"], h = fs["image_height"];
  if (w.empty() || !w.isInt()) return fail("image_width", "is missing or not an integer");
  if (h.empty() || !h.isInt()) return fail("image_height", "is missing or not an integer");
  c.image_width = static_cast<int>(w);
  c.image_height = static_cast<int>(h);
  if (c.image_width <= 0 || c.image_width > kMaxImageSide)
    return fail("image_width", "must be in 1..16384");
  if (c.image_height <= 0 || c.image_height > kMaxImageSide)
    return fail("image_height", "must be in 1..16384");
  if (c.camera.has_distortion() && !distortion_invertible(c)) 
    return fail("distortion_coefficients",
                "the lens model folds back inside the image (its radial function stops "
                "increasing before the image's corners), so it cannot be inverted: check k1 k2 k3");
  return c;
}

}  // namespace

std::optional<Calibration> load_calibration(const std::string& path, std::string* error) {
  try {
    return read_calibration(path, error);
  } catch (const std::exception& e) {  // OpenCV's FileNode accessors on a malformed tree
    if (error) *error = path + ": cannot parse: " + e.what();
    return std::nullopt;
  }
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
