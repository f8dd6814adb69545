// What the Python module's parts share (module.cpp: the module, the camera and the pose result;
// solvers.cpp: the solvers; overlay.cpp: the overlay pipeline; frames.cpp: Detector and Tracker
// on numpy frames): arguments read from numpy with the argument named in every error, the pose
// result as Python sees it, and bindings whose signatures `inspect` reads.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/metrics.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/detect/apriltag_detector.hpp"
#include "pipeline/overlay.hpp"

namespace artrack::python {

namespace py = pybind11;

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// ---- Signatures that inspect reads --------------------------------------------------------
// pybind11's own first docstring line ("solve(object: object, ...) -> artrack._artrack.
// PoseResult") is no signature inspect can parse (inspect.signature raised ValueError). With
// pybind11's lines turned off (py::options::disable_function_signatures), each docstring starts
// with the "name(params)\n--\n\n" line CPython turns into __text_signature__, written here from
// the very py::arg list the binding is given, so the two cannot drift apart.
namespace signature {
inline void part(std::string& s, const py::arg_v& a) {
  s += a.name;
  s += '=';
  s += a.value ? std::string(py::repr(a.value)) : std::string("None");
}
inline void part(std::string& s, const py::arg& a) { s += a.name; }
inline void part(std::string& s, const py::kw_only&) { s += '*'; }

template <typename Sig>
struct takes_kwargs : std::false_type {};
template <typename R, typename... Args>
struct takes_kwargs<R(Args...)>
    : std::bool_constant<(std::is_same_v<py::detail::intrinsic_t<Args>, py::kwargs> || ...)> {};
template <typename F>
inline constexpr bool kwargs_v =
    takes_kwargs<py::detail::function_signature_t<std::decay_t<F>>>::value;

template <typename... A>
std::string text(const std::string& name, bool method, bool kwargs, const std::string& doc,
                 const A&... args) {
  std::string s = name + "(";
  bool first = true;
  const auto sep = [&] {
    if (!first) s += ", ";
    first = false;
  };
  if (method) sep(), s += "self";
  ((sep(), part(s, args)), ...);
  if (kwargs) sep(), s += "**options";
  return s + ")\n--\n\n" + doc;
}
}  // namespace signature

// m.def / c.def / c.def_static with the signature line written from `args`.
template <typename F, typename... A>
py::module_& def_function(py::module_& m, const char* name, F&& f, const std::string& doc,
                          const A&... args) {
  const std::string d = signature::text(name, false, signature::kwargs_v<F>, doc, args...);
  return m.def(name, std::forward<F>(f), args..., d.c_str());
}
template <typename C, typename F, typename... A>
C& def_method(C& c, const char* name, F&& f, const std::string& doc, const A&... args) {
  const std::string d = signature::text(name, true, signature::kwargs_v<F>, doc, args...);
  return c.def(name, std::forward<F>(f), args..., d.c_str());
}
template <typename C, typename F, typename... A>
C& def_static(C& c, const char* name, F&& f, const std::string& doc, const A&... args) {
  const std::string d = signature::text(name, false, signature::kwargs_v<F>, doc, args...);
  return c.def_static(name, std::forward<F>(f), args..., d.c_str());
}
template <typename C, typename Init, typename... A>
C& def_init(C& c, Init&& init, const std::string& doc, const A&... args) {
  const std::string d = signature::text("__init__", true, false, doc, args...);
  return c.def(std::forward<Init>(init), args..., d.c_str());
}

// ---- Arguments from numpy ---------------------------------------------------------------

inline std::string type_name(const py::handle& value) {
  return py::str(py::type::of(value).attr("__name__"));
}

inline std::string shape_text(const py::array& a) {
  std::ostringstream s;
  s << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s << (i ? ", " : "") << a.shape(i);
  s << (a.ndim() == 1 ? ",)" : ")");
  return s.str();
}

// An argument as an array of doubles: numbers (ints, floats, bools) are converted, complex
// numbers are refused (numpy would drop their imaginary part with a warning), and so are
// strings and objects, with the argument named. Already a C-ordered float64 array: no copy.
inline Array real_array(const py::object& value, const char* name) {
  const py::array a = py::array::ensure(value);
  if (!a) {
    PyErr_Clear();
    throw py::type_error(std::string(name) + ": must be an array of numbers, got " +
                         type_name(value));
  }
  const char kind = a.dtype().kind();
  if (kind == 'c')
    throw py::type_error(std::string(name) + ": complex numbers are not points (take .real)");
  if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b')
    throw py::type_error(std::string(name) + ": must be an array of numbers, got dtype " +
                         std::string(py::str(a.dtype())));
  return Array::ensure(a);
}

// An N x K array of finite numbers; OpenCV's N x 1 x K (cv2.projectPoints, findChessboard-
// Corners, cv2.aruco) is the same points. A single point of K numbers is taken as N = 1 where
// `single_ok` (the camera's conversions); the solvers take point sets only, so that every
// solver refuses a 1-D array alike.
inline RowMatrix rows_of(const Array& a, int k, const char* name, bool single_ok = false) {
  const bool rows = a.ndim() == 2 && a.shape(1) == k;
  const bool opencv = a.ndim() == 3 && a.shape(1) == 1 && a.shape(2) == k;
  const bool single = single_ok && a.ndim() == 1 && a.shape(0) == k;
  if (!rows && !opencv && !single)
    throw py::value_error(std::string(name) + ": must be an N x " + std::to_string(k) +
                          " array (or N x 1 x " + std::to_string(k) + "), got shape " +
                          shape_text(a));
  const py::ssize_t n = single ? 1 : a.shape(0);
  RowMatrix m(n, k);
  const double* data = a.data();
  for (py::ssize_t i = 0; i < n * k; ++i) {
    if (!std::isfinite(data[i]))
      throw py::value_error(std::string(name) + "[" + std::to_string(i / k) + "][" +
                            std::to_string(i % k) + "]: must be finite");
    m.data()[i] = data[i];
  }
  return m;
}

// Each row (K numbers) of an N x K array through `f(row, i)` -> Vec2: an N x 2 array.
template <int K, typename F>
Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> map_rows(const Array& a,
                                                                   const char* name, F f) {
  const auto rows = rows_of(a, K, name, /*single_ok=*/true);
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> out(rows.rows(), 2);
  for (Eigen::Index i = 0; i < rows.rows(); ++i)
    out.row(i) = f(Eigen::Matrix<double, K, 1>(rows.row(i).transpose()), i).transpose();
  return out;
}

inline std::vector<Vec3> points3(const Array& a, const char* name) {
  const auto m = rows_of(a, 3, name);
  std::vector<Vec3> v(m.rows());
  for (Eigen::Index i = 0; i < m.rows(); ++i) v[i] = m.row(i).transpose();
  return v;
}

// Image points: pixels through the camera when there is one, else already normalized.
inline std::vector<Vec2> points2(const Array& a, const char* name,
                                 const std::optional<Camera>& camera) {
  const auto m = rows_of(a, 2, name);
  std::vector<Vec2> v(m.rows());
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    const Vec2 p = m.row(i).transpose();
    v[i] = camera ? camera->normalized_from_pixel(p) : p;
  }
  return v;
}

inline std::vector<Vec2> pixels_of(const Array& a, const char* name) {
  return points2(a, name, std::nullopt);
}

// A camera from a 3 x 3 matrix K (OpenCV's cameraMatrix: no skew, last row 0 0 1) and up to
// five distortion coefficients.
Camera camera_from_matrix(const py::object& k_in, const py::object& dist, const char* name);

// `camera=`: None, a Camera, a 3 x 3 matrix K or (fx, fy, cx, cy).
std::optional<Camera> camera_arg(const py::object& camera, const char* name = "camera");

// ---- Results ------------------------------------------------------------------------------

// A pose result as Python sees it: core's PoseResult plus what the CLI reports beside it.
struct PyPose {
  std::string status = "invalid_input";
  std::string method;
  std::string message;
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  bool has_pose = false;
  int iterations = 0;
  double objective = kNaN, residual_rms = kNaN, residual_px = kNaN, deformation = kNaN,
         predicted_error = kNaN;
  int points_used = 0;
  std::vector<int> assignment;  // match_points: image index per model point
  long bases_tried = 0;
  // match_points: other readings fit as well, or chance would (correspondence.hpp).
  bool ambiguous = false;
  double false_alarms = kNaN;
  std::optional<py::object> alternative;  // the planar ambiguity's other minimum (a PyPose)
  Mat6 covariance = Mat6::Constant(kNaN);  // solve(): core's PoseResult::covariance
  bool ok() const { return status == "ok"; }
};

inline py::object number_or_none(double v) {
  if (std::isfinite(v)) return py::float_(v);
  return py::none();
}

// A pose is reported when the solver produced one (ok, or not_converged with a finite pose), as
// `artrack solve` does; residual_px is the CLI's reprojection RMS through the camera.
PyPose to_py(const PoseResult& r, std::string method, const std::optional<Camera>& camera,
             const std::vector<Vec3>* object, const std::vector<Vec2>* image_px);

// Detector options from keywords (the names of overlay(): family, quad_decimate, quad_sigma,
// detector_threads, refine_edges, decode_sharpening, max_hamming, refine_corners); a value of
// the wrong type is a TypeError naming the option. Keys not of the detector are left alone.
void read_detector_options(const py::dict& args, detect::AprilTagOptions* options);

// An argument's value as T, or a TypeError naming it (pybind11's own message, "incompatible
// function arguments", names no argument; its cast_error surfaced as "RuntimeError: Unable to
// cast ..."). A float or a bool given where an integer is wanted is refused, not truncated.
template <typename T>
T value_as(const py::handle& value, const std::string& name) {
  const bool wrong = std::is_integral_v<T> && !std::is_same_v<T, bool> &&
                     (py::isinstance<py::float_>(value) || py::isinstance<py::bool_>(value));
  try {
    if (!wrong && !value.is_none()) return value.cast<T>();
  } catch (const py::cast_error&) {
  }
  const char* expected = std::is_same_v<T, bool>           ? "True or False"
                         : std::is_integral_v<T>           ? "an integer"
                         : std::is_same_v<T, std::string>  ? "a string"
                                                           : "a number";
  throw py::type_error(name + ": must be " + expected + ", got " + type_name(value));
}

// A file name: a str, bytes or os.PathLike.
inline std::string path_arg(const py::handle& value, const std::string& name) {
  const py::module_ os = py::module_::import("os");
  if (!py::isinstance<py::str>(value) && !py::isinstance<py::bytes>(value) &&
      !py::isinstance(value, os.attr("PathLike")))
    throw py::type_error(name + ": must be a path (str or os.PathLike), got " + type_name(value));
  return os.attr("fsdecode")(value).cast<std::string>();
}

// A keyword's value into `field` (left alone when absent or None).
template <typename T>
void read_option(const py::dict& args, const char* key, T& field) {
  if (!args.contains(key) || args[key].is_none()) return;
  field = value_as<T>(args[key], key);
}

// One row of poses.csv as the dict the package's FramePose is made from.
py::dict pose_row_dict(const app::PoseRow& r);

// The module's parts, one function per area, called by PYBIND11_MODULE in this order.
void bind_camera(py::module_& m);       // module.cpp: Camera
void bind_pose_result(py::module_& m);  // module.cpp: PoseResult
void bind_solvers(py::module_& m);      // solvers.cpp: solve, posit, npl, oi, planar, nll, ...
// overlay.cpp: _run_overlay and EXIT_CANCELLED; data_dir: the bundled data, found at import.
void bind_overlay(py::module_& m, const std::string& data_dir);
void bind_frames(py::module_& m);  // frames.cpp: Detector, Tracker

}  // namespace artrack::python
