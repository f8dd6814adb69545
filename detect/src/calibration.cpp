#include "artrack/detect/calibration.hpp"

#include "calibration_reader.hpp"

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
  // A calibration is a small text file: anything else is refused before it is parsed.
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size > (1u << 20)) return fail("", "not a calibration file (larger than 1 MiB)");
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail("", "cannot be read");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (unsigned char ch : text)
    if (ch < 0x20 && ch != '\n' && ch != '\r' && ch != '\t')
      return fail("", "not a text file (control or NUL bytes)");
  // Our own reader, not cv::FileStorage (calibration_reader.hpp says why).
  std::string why;
  const auto doc = calibration_text::parse(text, &why);
  if (!doc) return fail("", "not an OpenCV YAML/XML calibration: " + why);
  const auto find = [&](const char* name) -> const calibration_text::Entry* {
    const auto it = doc->entries.find(name);
    return it == doc->entries.end() ? nullptr : &it->second;
  };
  Calibration c;
  const auto* k_entry = find("camera_matrix");
  if (!k_entry) return fail("camera_matrix", "is missing");
  const auto k = calibration_text::matrix(*doc, *k_entry, 16, &why);
  if (!k) return fail("camera_matrix", why);
  if (k->rows != 3 || k->cols != 3) return fail("camera_matrix", "must be 3x3");
  for (double v : k->data)
    if (!std::isfinite(v)) return fail("camera_matrix", "must hold finite numbers");
  c.camera.fx = k->data[0];
  c.camera.fy = k->data[4];
  c.camera.cx = k->data[2];
  c.camera.cy = k->data[5];
  if (const auto* d_entry = find("distortion_coefficients")) {
    const auto d = calibration_text::matrix(*doc, *d_entry, 16, &why);
    if (!d) return fail("distortion_coefficients", why);
    if (d->rows != 1 && d->cols != 1)
      return fail("distortion_coefficients", "must be a vector (1 x n or n x 1)");
    for (size_t i = 0; i < d->data.size(); ++i) {
      if (!std::isfinite(d->data[i]))
        return fail("distortion_coefficients", "must hold finite numbers");
      if (i >= 5 && d->data[i] != 0)
        return fail("distortion_coefficients",
                    "only the 5-coefficient model (k1 k2 p1 p2 k3) is supported");
      if (i < 5) c.camera.dist[i] = d->data[i];
    }
  }
  if (!(c.camera.fx > 0) || !(c.camera.fy > 0))
    return fail("camera_matrix", "fx and fy (entries (0,0) and (1,1)) must be > 0");
  if (!c.camera.is_valid(&why)) return fail("camera_matrix", why);
  for (const char* name : {"image_width", "image_height"}) {
    const auto* entry = find(name);
    const auto value = entry ? calibration_text::integer(*entry) : std::nullopt;
    if (!value) return fail(name, "is missing or not an integer");
    if (*value <= 0 || *value > kMaxImageSide) return fail(name, "must be in 1..16384");
    (std::string(name) == "image_width" ? c.image_width : c.image_height) = static_cast<int>(*value);
  }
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
  } catch (const std::exception& e) {  // std::bad_alloc; the reader itself throws nothing
    if (error) *error = path + ": cannot be read: " + e.what();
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
