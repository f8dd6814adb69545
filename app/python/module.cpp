// The Python module's compiled half, `artrack._artrack` (pybind11): the camera model, every
// solver and the overlay pipeline on numpy arrays; Detector and Tracker on numpy frames are in
// frames.cpp. The package's __init__.py adds the result classes of the pipeline and the
// exceptions' Python-side conversions; the names users see are documented there, in the
// stubs (__init__.pyi) and in docs/REFERENCE.md.
//
// Conventions, as in the CLI: image points are pixels when a camera is given (undistorted
// through it, as `artrack solve` does), normalized coordinates (x/z, y/z) when not; poses are
// cam_from_object (X_cam = R X_object + t). A solver never raises for a geometric failure: its
// result's status says what happened, as in core/. Malformed arguments (shapes, unknown
// options) raise ValueError with the argument named, wrong types TypeError.
#include <dlfcn.h>
#include <pybind11/functional.h>

#include <sstream>
#include <string>

#include "artrack/detect/calibration.hpp"
#include "bindings.hpp"
#include "pipeline/data_dir.hpp"

namespace artrack::python {

namespace {

// The bundled data, found from this module's own file when it is imported (data_dir.hpp).
std::string module_data_dir() {
  static const char here = 0;  // any address inside this module
  Dl_info info{};
  if (dladdr(&here, &info) == 0 || info.dli_fname == nullptr) return "";
  return app::find_data_dir(info.dli_fname, ARTRACK_DATA_FROM_MODULE);
}

}  // namespace

// The Camera class: construction (focal lengths, a file, OpenCV's K), its fields and the
// pixel/normalized/projection maps.
void bind_camera(py::module_& m) {
  py::class_<Camera> camera_class(m, "Camera",
                            "Pinhole camera with OpenCV's distortion (k1 k2 p1 p2 k3). Where a "
                            "function takes camera=, a 3 x 3 matrix K or (fx, fy, cx, cy) does "
                            "too.");
  def_init(
      camera_class,
      py::init([](const py::object& fx_in, const py::object& fy_in, const py::object& cx_in,
                  const py::object& cy_in, const py::object& dist) {
        const double fx = value_as<double>(fx_in, "fx"), fy = value_as<double>(fy_in, "fy");
        const double cx = value_as<double>(cx_in, "cx"), cy = value_as<double>(cy_in, "cy");
        Mat3 k;
        k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
        return camera_from_matrix(py::cast(k), dist, "camera");
      }),
      "Focal lengths and principal point in pixels; dist: up to five coefficients.",
      py::arg("fx"), py::arg("fy"), py::arg("cx") = 0.0, py::arg("cy") = 0.0,
      py::arg("dist") = py::none());
  def_static(
      camera_class, "from_file",
      [](const py::object& path_in) {
        const std::string path = path_arg(path_in, "path");
        std::string error;
        const auto calib = detect::load_calibration(path, &error);
        if (!calib) throw py::value_error(error);
        return py::make_tuple(calib->camera, calib->image_width, calib->image_height);
      },
      "Reads an OpenCV calibration file (calib.yml): (camera, image_width, image_height).",
      py::arg("path"));
  def_static(
      camera_class, "from_matrix",
      [](const py::object& K, const py::object& dist) { return camera_from_matrix(K, dist, "K"); },
      "From OpenCV's cameraMatrix K (3 x 3, no skew) and distCoeffs (up to k1 k2 p1 p2 k3).",
      py::arg("K"), py::arg("dist") = py::none());
  camera_class.def_readonly("fx", &Camera::fx, "Focal length along x, pixels.")
      .def_readonly("fy", &Camera::fy, "Focal length along y, pixels.")
      .def_readonly("cx", &Camera::cx, "Principal point x, pixels (pixel centres at integers).")
      .def_readonly("cy", &Camera::cy, "Principal point y, pixels.")
      .def_property_readonly(
          "dist", [](const Camera& c) { return c.dist; },
          "The five distortion coefficients k1 k2 p1 p2 k3 (a list).")
      .def_property_readonly(
          "K",
          [](const Camera& c) {
            Mat3 k;
            k << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1;
            return k;
          },
          "The 3 x 3 camera matrix (numpy), as OpenCV's cameraMatrix.")
      .def_property_readonly("has_distortion", &Camera::has_distortion,
                             "Whether any distortion coefficient is non-zero.");
  def_method(
      camera_class, "normalized_from_pixel",
      [](const Camera& c, const py::object& px_in) {
        const Array px = real_array(px_in, "pixels");
        return map_rows<2>(px, "pixels",
                           [&](const Vec2& p, Eigen::Index) { return c.normalized_from_pixel(p); });
      },
      "Undistorted normalized coordinates (N x 2) of pixels (N x 2, N x 1 x 2 or one point).",
      py::arg("pixels"));
  def_method(
      camera_class, "pixel_from_normalized",
      [](const Camera& c, const py::object& xy_in) {
        const Array xy = real_array(xy_in, "normalized");
        return map_rows<2>(xy, "normalized",
                           [&](const Vec2& x, Eigen::Index) { return c.pixel_from_normalized(x); });
      },
      "Pixels (N x 2, distortion applied) of normalized coordinates (N x 2).",
      py::arg("normalized"));
  def_method(
      camera_class, "project",
      [](const Camera& c, const py::object& points_in) {
        const Array points = real_array(points_in, "points");
        return map_rows<3>(points, "points", [&](const Vec3& q, Eigen::Index i) {
          if (!(q.z() > 0))
            throw py::value_error("points[" + std::to_string(i) + "]: z must be > 0");
          return c.project(q);
        });
      },
      "Pixels (N x 2) of camera-frame points (N x 3, z > 0).", py::arg("points"));
  camera_class.def("__repr__", [](const Camera& c) {
    std::ostringstream s;
    s << "Camera(fx=" << c.fx << ", fy=" << c.fy << ", cx=" << c.cx << ", cy=" << c.cy
      << ", dist=[" << c.dist[0] << ", " << c.dist[1] << ", " << c.dist[2] << ", " << c.dist[3]
      << ", " << c.dist[4] << "])";
    return s.str();
  });
}

// The PoseResult class every solver returns.
void bind_pose_result(py::module_& m) {
  const auto pose_or_none = [](auto get) {
    return [get](const PyPose& p) -> py::object { return p.has_pose ? py::cast(get(p)) : py::none(); };
  };
  const auto number = [](double PyPose::*field) {
    return [field](const PyPose& p) { return number_or_none(p.*field); };
  };
  py::class_<PyPose>(m, "PoseResult",
                     "A solver's answer: its status, the pose cam_from_object (X_cam = R X_obj "
                     "+ t) and its figures. Figures a solver does not compute are None.")
      .def_readonly("status", &PyPose::status,
                    "ok, too_few, degenerate, not_converged or invalid_input (the CLI's words).")
      .def_property_readonly("ok", &PyPose::ok, "status == 'ok'.")
      .def_readonly("method", &PyPose::method,
                    "The method that produced the pose (what method='auto' chose).")
      .def_readonly("message", &PyPose::message, "Why, when the status is not ok.")
      .def_property_readonly("R", pose_or_none([](const PyPose& p) { return p.R; }),
                             "Rotation cam_from_object, 3 x 3 (None without a pose).")
      .def_property_readonly("t", pose_or_none([](const PyPose& p) { return p.t; }),
                             "Translation cam_from_object, (3,), the scene's units.")
      .def_property_readonly(
          "rvec", pose_or_none([](const PyPose& p) { return Vec3(rodrigues_from_rotation(p.R)); }),
          "R as a Rodrigues vector (OpenCV's rvec), (3,).")
      .def_readonly("iterations", &PyPose::iterations, "Iterations of the iterative methods.")
      .def_property_readonly("objective", number(&PyPose::objective),
                             "The solver's own objective at the pose.")
      .def_property_readonly("residual_rms", number(&PyPose::residual_rms),
                             "RMS image residual in normalized coordinates.")
      .def_property_readonly("residual_px", number(&PyPose::residual_px),
                             "RMS reprojection error in pixels (with a camera): the CLI's "
                             "reprojection_rms_px.")
      .def_property_readonly("deformation", number(&PyPose::deformation),
                             "POS deformation of the chosen assignment (match_points).")
      .def_property_readonly("predicted_error", number(&PyPose::predicted_error),
                             "NPL's / NLL's predicted relative error at assumed_noise_px.")
      .def_readonly("points_used", &PyPose::points_used, "Points (or lines) the pose rests on.")
      .def_readonly("assignment", &PyPose::assignment,
                    "match_points: the image index of each model point.")
      .def_readonly("bases_tried", &PyPose::bases_tried,
                    "match_points: four-point bases tried.")
      .def_readonly("ambiguous", &PyPose::ambiguous,
                    "match_points: another reading fits as well, or chance would.")
      .def_property_readonly("false_alarms", number(&PyPose::false_alarms),
                             "match_points: expected chance matches as good.")
      .def_property_readonly(
          "covariance",
          [](const PyPose& p) -> py::object {
            return p.ok() && p.covariance.allFinite() ? py::cast(p.covariance) : py::none();
          },
          "solve() only: the pose's first-order covariance, a 6x6 array over (wx, wy, wz, tx, "
          "ty, tz): the rotation error R_est R_true^T as small angles about the camera's axes "
          "(radians), then the error of t (the object points' units). Gauss-Newton, "
          "sigma^2 (J^T J)^-1, at image noise sigma isotropic in pixels with a camera "
          "(normalized units without), sigma estimated from the residual over 2N - 6 degrees "
          "of freedom or stated by noise_px=. None when not ok, for lines and from the "
          "single-method functions")
      .def_property_readonly(
          "alternative", [](const PyPose& p) { return p.alternative.value_or(py::none()); },
          "The planar ambiguity's other minimum (a PoseResult), or None.")
      .def("__repr__", [](const PyPose& p) {
        std::ostringstream s;
        s << "PoseResult(status=" << p.status << ", method=" << p.method;
        if (p.has_pose) s << ", t=[" << p.t.x() << ", " << p.t.y() << ", " << p.t.z() << "]";
        if (std::isfinite(p.residual_px)) s << ", residual_px=" << p.residual_px;
        s << ")";
        return s.str();
      });
}

}  // namespace artrack::python

PYBIND11_MODULE(_artrack, m) {
  using namespace artrack;
  using namespace artrack::python;
  // Every docstring below starts with its own signature line (bindings.hpp: def_function).
  py::options signature_lines;
  signature_lines.disable_function_signatures();
  m.doc() = "artrack's compiled core: camera model, pose solvers, tag detection and tracking on "
            "frames, the overlay pipeline";
  m.attr("__version__") = ARTRACK_VERSION;
  // Found now: a module path relative to the working folder means this folder, not a later one.
  const std::string data_dir = module_data_dir();
  m.attr("_data_dir") = data_dir;
  bind_camera(m);
  bind_pose_result(m);
  bind_solvers(m);
  bind_overlay(m, data_dir);
  bind_frames(m);
}
