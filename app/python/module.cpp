// The Python module's compiled half, `artrack._artrack` (pybind11): the camera model, every
// solver and the overlay pipeline on numpy arrays. The package's __init__.py adds the result
// classes of the pipeline and the exceptions' Python-side conversions; the names users see are
// documented there and in docs/REFERENCE.md.
//
// Conventions, as in the CLI: image points are pixels when a camera is given (undistorted
// through it, as `artrack solve` does), normalized coordinates (x/z, y/z) when not; poses are
// cam_from_object (X_cam = R X_object + t). A solver never raises for a geometric failure: its
// result's status says what happened, as in core/. Malformed arguments (shapes, unknown
// options) raise ValueError with the argument named.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <exception>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/correspondence.hpp"
#include "artrack/core/metrics.hpp"
#include "artrack/core/nll.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/detect/calibration.hpp"
#include "pipeline/overlay.hpp"
#include "commands/solve_command.hpp"

namespace py = pybind11;

namespace artrack::python {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// An argument as an array of doubles: numbers (ints, floats, bools) are converted, complex
// numbers are refused (numpy would drop their imaginary part with a warning), and so are
// strings and objects, with the argument named.
Array real_array(const py::object& value, const char* name) {
  const py::array a = py::array::ensure(value);
  if (!a) {
    PyErr_Clear();
    throw py::type_error(std::string(name) + ": must be an array of numbers");
  }
  const char kind = a.dtype().kind();
  if (kind == 'c')
    throw py::type_error(std::string(name) + ": complex numbers are not points (take .real)");
  if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b')
    throw py::type_error(std::string(name) + ": must be an array of numbers, got dtype " +
                         std::string(py::str(a.dtype())));
  return Array::ensure(a);
}

// An N x K array of finite numbers. A single point of K numbers is taken as N = 1 where
// `single_ok` (the camera's conversions); the solvers take point sets, N x K only, so that
// every solver refuses a 1-D array alike (posit and oi returned a status where solve raised).
Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows_of(
    const Array& a, int k, const char* name, bool single_ok = false) {
  const auto shape_text = [&] {
    std::ostringstream s;
    s << "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s << (i ? ", " : "") << a.shape(i);
    s << (a.ndim() == 1 ? ",)" : ")");
    return s.str();
  };
  if (!((a.ndim() == 2 && a.shape(1) == k) || (single_ok && a.ndim() == 1 && a.shape(0) == k)))
    throw py::value_error(std::string(name) + ": must be an N x " + std::to_string(k) +
                          " array, got shape " + shape_text());
  const py::ssize_t n = a.ndim() == 2 ? a.shape(0) : 1;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(n, k);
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
Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> map_rows(const Array& a, const char* name,
                                                                   F f) {
  const auto rows = rows_of(a, K, name, /*single_ok=*/true);
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> out(rows.rows(), 2);
  for (Eigen::Index i = 0; i < rows.rows(); ++i)
    out.row(i) = f(Eigen::Matrix<double, K, 1>(rows.row(i).transpose()), i).transpose();
  return out;
}

std::vector<Vec3> points3(const Array& a, const char* name) {
  const auto m = rows_of(a, 3, name);
  std::vector<Vec3> v(m.rows());
  for (Eigen::Index i = 0; i < m.rows(); ++i) v[i] = m.row(i).transpose();
  return v;
}

// Image points: pixels through the camera when there is one, else already normalized.
std::vector<Vec2> points2(const Array& a, const char* name, const std::optional<Camera>& camera) {
  const auto m = rows_of(a, 2, name);
  std::vector<Vec2> v(m.rows());
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    const Vec2 p = m.row(i).transpose();
    v[i] = camera ? camera->normalized_from_pixel(p) : p;
  }
  return v;
}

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

py::object number_or_none(double v) {
  if (std::isfinite(v)) return py::float_(v);
  return py::none();
}

// A pose is reported when the solver produced one (ok, or not_converged with a finite pose), as
// `artrack solve` does; residual_px is the CLI's reprojection RMS through the camera.
PyPose to_py(const PoseResult& r, std::string method, const std::optional<Camera>& camera,
             const std::vector<Vec3>* object, const std::vector<Vec2>* image_px) {
  PyPose p;
  p.status = std::string(to_string(r.status));
  p.method = std::move(method);
  p.message = r.message;
  p.iterations = r.iterations;
  p.objective = r.objective;
  p.residual_rms = r.residual_rms;
  p.deformation = r.deformation;
  p.predicted_error = r.predicted_error;
  p.points_used = r.points_used;
  p.covariance = r.covariance;
  p.has_pose = r.cam_from_object.is_finite() && r.status != Status::invalid_input &&
               r.status != Status::too_few && r.status != Status::degenerate;
  if (p.has_pose) {
    p.R = r.cam_from_object.rotation;
    p.t = r.cam_from_object.translation;
    if (camera && object && image_px)
      p.residual_px = reprojection_rms_px(*camera, r.cam_from_object, *object, *image_px);
  }
  return p;
}

std::vector<Vec2> pixels_of(const Array& a, const char* name) {
  return points2(a, name, std::nullopt);
}

Pose pose_from(const py::object& start, const char* name) {
  // A previous result, or a pair (R, t).
  if (py::isinstance<PyPose>(start)) {
    const PyPose& p = start.cast<const PyPose&>();
    if (!p.has_pose) throw py::value_error(std::string(name) + ": that result holds no pose");
    return {p.R, p.t};
  }
  try {
    const auto pair = start.cast<std::pair<Mat3, Vec3>>();
    return {pair.first, pair.second};
  } catch (const py::cast_error&) {
    throw py::value_error(std::string(name) +
                          ": must be a pose result or a pair (R 3x3, t 3) of arrays");
  }
}

SolveOptions options_from(const py::dict& kwargs, const Camera& camera) {
  const py::module_ json = py::module_::import("json");
  const std::string text = py::str(json.attr("dumps")(kwargs));
  SolveOptions options;
  std::string error;
  if (!app::parse_solve_options(text, camera, &options, &error)) throw py::value_error(error);
  return options;
}

Method method_from(const std::string& name) {
  const auto m = method_from_string(name);
  if (!m)
    throw py::value_error("method: must be one of posit, posit+oi, npl, npl+oi, oi, planar, "
                          "planar+oi, nll, nll+oi, auto (got \"" + name + "\")");
  return *m;
}

// Points (N x 3 and N x 2) or lines (N x 6 and N x 4, two points each) through core's solve().
PyPose solve_any(const Array& object, const Array& image, const std::optional<Camera>& camera,
                 const std::string& method_name, const py::dict& kwargs) {
  const Method method = method_from(method_name);
  const Camera cam = camera.value_or(Camera{});
  SolveOptions options = options_from(kwargs, cam);
  if (camera) options.covariance.camera = &*camera;  // the covariance's noise in pixels
  if (object.ndim() == 2 && object.shape(1) == 6) {
    const auto o = rows_of(object, 6, "object");
    const auto i = rows_of(image, 4, "image");
    if (o.rows() != i.rows())
      throw py::value_error("object has " + std::to_string(o.rows()) + " lines but image has " +
                            std::to_string(i.rows()));
    std::vector<ObjectLine> lines(o.rows());
    std::vector<ImageLine> seen(o.rows());
    for (Eigen::Index k = 0; k < o.rows(); ++k) {
      lines[k] = {o.row(k).head<3>().transpose(), o.row(k).tail<3>().transpose()};
      Vec2 a = i.row(k).head<2>().transpose(), b = i.row(k).tail<2>().transpose();
      if (camera) a = camera->normalized_from_pixel(a), b = camera->normalized_from_pixel(b);
      seen[k] = {a, b};
    }
    const PoseResult solved = solve_lines(method, lines, seen, options);
    PyPose p = to_py(solved, std::string(to_string(solved.method)), camera, nullptr, nullptr);
    p.points_used = static_cast<int>(lines.size());
    if (p.has_pose && camera) {
      // The CLI's figure: RMS distance in pixels of the projected line points to the lines.
      double sum = 0;
      bool front = true;
      for (Eigen::Index k = 0; k < o.rows(); ++k) {
        const Vec2 a = i.row(k).head<2>().transpose(), b = i.row(k).tail<2>().transpose();
        const Vec2 d = (b - a).normalized();
        for (const Vec3& x : {lines[k].a, lines[k].b}) {
          const Vec3 q = solved.cam_from_object * x;
          if (!(q.z() > 0)) front = false;
          const Vec2 e = camera->project(q) - a;
          const double dist = e.x() * d.y() - e.y() * d.x();
          sum += dist * dist;
        }
      }
      p.residual_px = front ? std::sqrt(sum / (2.0 * static_cast<double>(o.rows()))) : kNaN;
    }
    return p;
  }
  const auto obj = points3(object, "object");
  const auto px = pixels_of(image, "image");
  const auto img = points2(image, "image", camera);
  if (obj.size() != img.size())
    throw py::value_error("object has " + std::to_string(obj.size()) + " points but image has " +
                          std::to_string(img.size()));
  const PoseResult solved = solve(method, obj, img, options);
  PyPose p = to_py(solved, std::string(to_string(solved.method)), camera, &obj, &px);
  if (solved.alternative())
    p.alternative = py::cast(to_py(*solved.alternative(), p.method, camera, &obj, &px));
  return p;
}

std::optional<Camera> camera_arg(const py::object& camera) {
  if (camera.is_none()) return std::nullopt;
  return camera.cast<Camera>();
}

// The overlay pipeline in this process. Returns (exit code, messages, rows, timing JSON text,
// TUM files); the package's overlay() turns that into results or exceptions.
py::tuple run_overlay_py(const py::dict& args, const py::object& progress) {
  app::OverlayOptions o;
  const auto str = [&](const char* key, std::string& field) {
    if (args.contains(key) && !args[key].is_none()) field = py::str(args[key]);
  };
  str("video", o.video);
  str("calib", o.calib);
  str("scene", o.scene);
  str("out", o.out);
  str("poses", o.poses);
  str("timing", o.timing);
  str("tum", o.tum);
  str("codec", o.codec);
  str("gl_backend", o.gl_backend);
  str("family", o.detector.family);
  if (args.contains("frames") && !args["frames"].is_none()) {
    std::string error;
    if (!app::parse_frame_range(py::str(args["frames"]), &o.first_frame, &o.last_frame, &error))
      throw py::value_error(error.substr(2));  // "frames: ..." without the CLI's dashes
  }
  // A value of the wrong type is a TypeError naming the option (pybind11's own cast_error
  // surfaced as "RuntimeError: Unable to cast ...").
  const auto num = [&](const char* key, auto& field) {
    using T = std::remove_reference_t<decltype(field)>;
    if (!args.contains(key) || args[key].is_none()) return;
    try {
      field = args[key].cast<T>();
    } catch (const py::cast_error&) {
      const char* expected = std::is_same_v<T, bool>       ? "True or False"
                             : std::is_integral_v<T>       ? "an integer"
                                                           : "a number";
      throw py::type_error(std::string(key) + ": must be " + expected + ", got " +
                           std::string(py::str(py::type::of(args[key]).attr("__name__"))));
    }
  };
  num("quad_decimate", o.detector.quad_decimate);
  num("quad_sigma", o.detector.quad_sigma);
  num("detector_threads", o.detector.nthreads);
  num("refine_edges", o.detector.refine_edges);
  num("decode_sharpening", o.detector.decode_sharpening);
  num("max_hamming", o.detector.max_hamming);
  num("refine_corners", o.detector.refine_corners);
  num("guided_detection", o.guide.enabled);
  num("full_scan_every", o.guide.full_scan_every);
  num("assumed_noise_px", o.assumed_noise_px);
  num("draw_evidence", o.draw_evidence);
  num("smooth", o.smooth);
  num("smooth_lag", o.smooth_lag);
  num("covariance", o.covariance);
  bool sequential = false;
  num("sequential", sequential);
  o.pipelined = !sequential;
  if (o.assumed_noise_px < 0 || !std::isfinite(o.assumed_noise_px))
    throw py::value_error("assumed_noise_px: must be a finite number >= 0");
  o.progress = false;  // the callback replaces the stderr line
  std::ostringstream log;
  o.log = &log;
  app::OverlayReport report;
  o.report = &report;
  std::exception_ptr raised;
  // On the calling thread, once per written frame: Python's signal handlers run here (Ctrl-C
  // cancels the run cleanly), then the user's callback; an exception from either cancels.
  o.on_frame = [&](long written, long expected) {
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (!progress.is_none()) {
        const py::object total = expected < 0 ? py::object(py::none()) : py::object(py::int_(expected));
        const py::object r = progress(written, total);
        if (r.is_none()) return true;
        bool go_on = true;
        try {
          go_on = r.cast<bool>();
        } catch (const py::cast_error&) {
          throw py::type_error("progress: must return True, False or None, got " +
                               std::string(py::str(py::type::of(r).attr("__name__"))));
        }
        if (!go_on) return false;
      }
      return true;
    } catch (...) {
      raised = std::current_exception();
      return false;
    }
  };
  int code;
  {
    py::gil_scoped_release release;
    code = app::run_overlay(o);
  }
  if (raised) std::rethrow_exception(raised);
  py::list rows;
  for (const app::PoseRow& r : report.rows) {
    py::dict row;
    row["frame"] = r.frame;
    row["time_s"] = r.time_s;
    row["target"] = r.target;
    row["status"] = std::string(track::to_string(r.status));
    row["method"] = std::string(track::to_string(r.method));
    if (r.ok()) {
      row["R"] = Mat3(r.cam_from_target.rotation);
      row["t"] = Vec3(r.cam_from_target.translation);
      row["rvec"] = Vec3(rodrigues_from_rotation(r.cam_from_target.rotation));
      row["rms_px"] = number_or_none(r.rms_px);
    } else {
      for (const char* key : {"R", "t", "rvec", "rms_px"}) row[key] = py::none();
    }
    row["points"] = r.points;
    row["track"] = std::string(track::to_string(r.track));
    row["predicted_error"] = number_or_none(r.predicted_error);
    row["confidence"] = number_or_none(r.confidence);
    row["covariance"] = r.ok() && r.covariance.allFinite() ? py::cast(r.covariance)
                                                            : py::object(py::none());
    rows.append(row);
  }
  return py::make_tuple(code, log.str(), rows, report.timing_json, report.tum_files);
}

}  // namespace
}  // namespace artrack::python

PYBIND11_MODULE(_artrack, m) {
  using namespace artrack;
  using namespace artrack::python;
  m.doc() = "artrack's compiled core: camera model, pose solvers, the overlay pipeline";
  m.attr("__version__") = ARTRACK_VERSION;

  py::class_<Camera>(m, "Camera", "Pinhole camera with OpenCV's distortion (k1 k2 p1 p2 k3)")
      .def(py::init([](double fx, double fy, double cx, double cy, std::vector<double> dist) {
             if (dist.size() > 5)
               throw py::value_error("dist: at most 5 coefficients (k1 k2 p1 p2 k3)");
             Camera c;
             c.fx = fx, c.fy = fy, c.cx = cx, c.cy = cy;
             for (size_t i = 0; i < dist.size(); ++i) c.dist[i] = dist[i];
             std::string why;
             if (!c.is_valid(&why)) throw py::value_error(why);
             return c;
           }),
           py::arg("fx"), py::arg("fy"), py::arg("cx") = 0.0, py::arg("cy") = 0.0,
           py::arg("dist") = std::vector<double>{})
      .def_static(
          "from_file",
          [](const std::string& path) {
            std::string error;
            const auto calib = detect::load_calibration(path, &error);
            if (!calib) throw py::value_error(error);
            return py::make_tuple(calib->camera, calib->image_width, calib->image_height);
          },
          py::arg("path"),
          "Reads an OpenCV calibration file: (camera, image_width, image_height)")
      .def_readonly("fx", &Camera::fx)
      .def_readonly("fy", &Camera::fy)
      .def_readonly("cx", &Camera::cx)
      .def_readonly("cy", &Camera::cy)
      .def_property_readonly("dist", [](const Camera& c) { return c.dist; })
      .def_property_readonly("K",
                             [](const Camera& c) {
                               Mat3 k;
                               k << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1;
                               return k;
                             })
      .def_property_readonly("has_distortion", &Camera::has_distortion)
      .def(
          "normalized_from_pixel",
          [](const Camera& c, const py::object& px_in) {
        const Array px = real_array(px_in, "pixels");
            return map_rows<2>(px, "pixels", [&](const Vec2& p, Eigen::Index) {
              return c.normalized_from_pixel(p);
            });
          },
          py::arg("pixels"), "Undistorted normalized coordinates (N x 2) of pixels (N x 2)")
      .def(
          "pixel_from_normalized",
          [](const Camera& c, const py::object& xy_in) {
        const Array xy = real_array(xy_in, "normalized");
            return map_rows<2>(xy, "normalized", [&](const Vec2& x, Eigen::Index) {
              return c.pixel_from_normalized(x);
            });
          },
          py::arg("normalized"), "Pixels (distortion applied) of normalized coordinates")
      .def(
          "project",
          [](const Camera& c, const py::object& points_in) {
        const Array points = real_array(points_in, "points");
            return map_rows<3>(points, "points", [&](const Vec3& q, Eigen::Index i) {
              if (!(q.z() > 0))
                throw py::value_error("points[" + std::to_string(i) + "]: z must be > 0");
              return c.project(q);
            });
          },
          py::arg("points"), "Pixels of camera-frame points (N x 3, z > 0)")
      .def("__repr__", [](const Camera& c) {
        std::ostringstream s;
        s << "Camera(fx=" << c.fx << ", fy=" << c.fy << ", cx=" << c.cx << ", cy=" << c.cy
          << ", dist=[" << c.dist[0] << ", " << c.dist[1] << ", " << c.dist[2] << ", "
          << c.dist[3] << ", " << c.dist[4] << "])";
        return s.str();
      });

  py::class_<PyPose>(m, "PoseResult",
                     "A solver's answer: status, pose cam_from_object (R, t), its figures")
      .def_readonly("status", &PyPose::status)
      .def_property_readonly("ok", &PyPose::ok)
      .def_readonly("method", &PyPose::method)
      .def_readonly("message", &PyPose::message)
      .def_property_readonly("R", [](const PyPose& p) -> py::object {
        return p.has_pose ? py::cast(p.R) : py::none();
      })
      .def_property_readonly("t", [](const PyPose& p) -> py::object {
        return p.has_pose ? py::cast(p.t) : py::none();
      })
      .def_property_readonly("rvec", [](const PyPose& p) -> py::object {
        return p.has_pose ? py::cast(Vec3(rodrigues_from_rotation(p.R))) : py::none();
      })
      .def_readonly("iterations", &PyPose::iterations)
      .def_property_readonly("objective", [](const PyPose& p) { return number_or_none(p.objective); })
      .def_property_readonly("residual_rms",
                             [](const PyPose& p) { return number_or_none(p.residual_rms); })
      .def_property_readonly("residual_px",
                             [](const PyPose& p) { return number_or_none(p.residual_px); })
      .def_property_readonly("deformation",
                             [](const PyPose& p) { return number_or_none(p.deformation); })
      .def_property_readonly("predicted_error",
                             [](const PyPose& p) { return number_or_none(p.predicted_error); })
      .def_readonly("points_used", &PyPose::points_used)
      .def_readonly("assignment", &PyPose::assignment)
      .def_readonly("bases_tried", &PyPose::bases_tried)
      .def_readonly("ambiguous", &PyPose::ambiguous)
      .def_property_readonly("false_alarms",
                             [](const PyPose& p) { return number_or_none(p.false_alarms); })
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
      .def_property_readonly("alternative",
                             [](const PyPose& p) { return p.alternative.value_or(py::none()); })
      .def("__repr__", [](const PyPose& p) {
        std::ostringstream s;
        s << "PoseResult(status=" << p.status << ", method=" << p.method;
        if (p.has_pose) s << ", t=[" << p.t.x() << ", " << p.t.y() << ", " << p.t.z() << "]";
        if (std::isfinite(p.residual_px)) s << ", residual_px=" << p.residual_px;
        s << ")";
        return s.str();
      });

  m.def(
      "solve",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         const std::string& method, const py::kwargs& options) {
        const Array object = real_array(object_in, "object");
        const Array image = real_array(image_in, "image");
        return solve_any(object, image, camera_arg(camera), method, options);
      },
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("method") = "auto",
      "Pose from points (object N x 3, image N x 2) or lines (N x 6 and N x 4: two points each) "
      "by any method; keyword options as in `artrack solve`'s \"options\" (max_iterations, "
      "posit_stop, posit_epsilon, oi_weighting, oi_tolerance, assumed_noise_px, noise_px, "
      "npl_max_linear_points)");

  m.def(
      "posit",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         const py::object& warm_start, int max_iterations, const std::string& stop,
         double epsilon) {
        const Array object = real_array(object_in, "object");
        const Array image = real_array(image_in, "image");
        const auto cam = camera_arg(camera);
        const auto obj = points3(object, "object");
        const auto px = pixels_of(image, "image");
        const auto img = points2(image, "image", cam);
        PositOptions options;
        options.max_iterations = max_iterations;
        if (stop == "epsilon")
          options.stop = PositStop::epsilon;
        else if (stop == "quantized")
          options.stop = PositStop::quantized;
        else
          throw py::value_error("stop: must be \"epsilon\" or \"quantized\"");
        options.epsilon_threshold = epsilon;
        if (cam) options.quantization_scale = std::sqrt(cam->fx * cam->fy);
        Pose start;
        if (!warm_start.is_none()) {
          start = pose_from(warm_start, "warm_start");
          options.warm_start = &start;
        }
        if (!options.is_valid()) throw py::value_error("max_iterations, epsilon: out of range");
        return to_py(posit(obj, img, options), "posit", cam, &obj, &px);
      },
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("warm_start") = py::none(), py::arg("max_iterations") = 100,
      py::arg("stop") = "epsilon", py::arg("epsilon") = 1e-9,
      "POSIT (DeMenthon & Davis): >= 4 non-coplanar points; warm_start: a previous pose");

  m.def(
      "npl",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         double assumed_noise_px, int max_linear_points) {
        const Array object = real_array(object_in, "object");
        const Array image = real_array(image_in, "image");
        const auto cam = camera_arg(camera);
        const auto obj = points3(object, "object");
        const auto px = pixels_of(image, "image");
        const auto img = points2(image, "image", cam);
        NplOptions options;
        options.max_linear_points = max_linear_points;
        if (assumed_noise_px > 0) {
          if (!cam) throw py::value_error("assumed_noise_px: needs a camera");
          options.assumed_noise = cam->normalized_length(assumed_noise_px);
        }
        if (!options.is_valid()) throw py::value_error("max_linear_points: out of range");
        return to_py(npl(obj, img, options), "npl", cam, &obj, &px);
      },
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("assumed_noise_px") = 0.0, py::arg("max_linear_points") = 8,
      "NPL (Ansar & Daniilidis): linear pose from >= 4 points, coplanar or not; with "
      "assumed_noise_px the predicted error of sec. 3.2");

  m.def(
      "oi",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         const py::object& initial, const std::string& weighting, int max_iterations,
         double tolerance) {
        const Array object = real_array(object_in, "object");
        const Array image = real_array(image_in, "image");
        const auto cam = camera_arg(camera);
        const auto obj = points3(object, "object");
        const auto px = pixels_of(image, "image");
        const auto img = points2(image, "image", cam);
        OiOptions options;
        options.max_iterations = max_iterations;
        options.relative_tolerance = tolerance;
        if (weighting == "depth")
          options.weighting = OiWeighting::depth;
        else if (weighting == "none")
          options.weighting = OiWeighting::none;
        else
          throw py::value_error("weighting: must be \"depth\" or \"none\"");
        if (!options.is_valid()) throw py::value_error("max_iterations, tolerance: out of range");
        const PoseResult r = initial.is_none()
                                 ? oi(obj, img, options)
                                 : oi_refine(obj, img, pose_from(initial, "initial"), options);
        return to_py(r, "oi", cam, &obj, &px);
      },
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("initial") = py::none(), py::arg("weighting") = "depth",
      py::arg("max_iterations") = 100, py::arg("tolerance") = 1e-3,
      "Orthogonal iteration (Lu, Hager & Mjolsness) from its weak-perspective start or from "
      "`initial` (a result or (R, t))");

  m.def(
      "planar",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera, bool refine) {
        const Array object = real_array(object_in, "object");
        const Array image = real_array(image_in, "image");
        const auto cam = camera_arg(camera);
        const auto obj = points3(object, "object");
        const auto px = pixels_of(image, "image");
        const auto img = points2(image, "image", cam);
        PlanarOptions options;
        options.refine_with_oi = refine;
        const PoseResult r = planar_pose(obj, img, options);
        const std::string method(to_string(r.method));
        py::list solutions;
        PyPose best = to_py(r, method, cam, &obj, &px);
        if (r.ok()) solutions.append(best);
        for (const PoseResult& other : r.alternatives) {
          solutions.append(to_py(other, method, cam, &obj, &px));
          best.alternative = solutions[solutions.size() - 1];
        }
        return py::make_tuple(best, solutions);
      },
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("refine") = false,
      "Planar pose, both minima of the two-fold ambiguity: (best, [solutions best first])");

  m.def(
      "nll",
      [](const py::object& object_lines_in, const py::object& image_lines_in, const py::object& camera,
         bool refine) {
        const Array object_lines = real_array(object_lines_in, "object_lines");
        const Array image_lines = real_array(image_lines_in, "image_lines");
        return solve_any(object_lines, image_lines, camera_arg(camera),
                         refine ? "nll+oi" : "nll", py::dict());
      },
      py::arg("object_lines"), py::arg("image_lines"), py::arg("camera") = py::none(),
      py::arg("refine") = false,
      "NLL (Ansar & Daniilidis): pose from >= 4 lines; object_lines N x 6 (two 3D points "
      "each), image_lines N x 4 (two image points each); refine: OI on the lines");

  m.def(
      "match_points",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         const py::object& prior, double gate_px, int confirm) {
        const Array object = real_array(object_in, "object");
        const Array image = real_array(image_in, "image");
        const auto cam = camera_arg(camera);
        const auto obj = points3(object, "object");
        const auto px = pixels_of(image, "image");
        const auto img = points2(image, "image", cam);
        MatchOptions options;
        Pose start;
        if (!prior.is_none()) {
          start = pose_from(prior, "prior");
          options.prior = &start;
        }
        if (gate_px > 0) {
          if (!cam) throw py::value_error("gate_px: needs a camera");
          options.gate = cam->normalized_length(gate_px);
        }
        options.confirm = confirm;
        if (!options.is_valid()) throw py::value_error("gate_px, confirm: out of range");
        const MatchResult r = match_points(obj, img, options);
        PyPose p = to_py(r.pose, "match", cam, nullptr, nullptr);
        p.deformation = r.deformation;
        p.bases_tried = r.bases_tried;
        p.ambiguous = r.ambiguous;
        p.false_alarms = r.false_alarms;
        if (r.pose.ok()) {
          p.assignment = r.assignment;
          if (cam) {
            std::vector<Vec2> assigned;
            for (int j : r.assignment) assigned.push_back(px[j]);
            p.residual_px = reprojection_rms_px(*cam, r.pose.cam_from_object, obj, assigned);
          }
        }
        return p;
      },
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("prior") = py::none(), py::arg("gate_px") = 0.0, py::arg("confirm") = 5,
      "Unlabeled image points (spurious ones allowed) matched to the model by the minimum POS "
      "deformation (DeMenthon & Davis sec. 12); result.assignment[i] is model point i's image "
      "index");

  m.def(
      "solve_json",
      [](const std::string& text) {
        std::ostringstream out, err;
        const int code = app::run_solve(text, "solve_json", out, err);
        return py::make_tuple(code, out.str(), err.str());
      },
      py::arg("text"), "`artrack solve` on a JSON document: (exit code, stdout, stderr)");

  m.def("_run_overlay", &run_overlay_py, py::arg("args"), py::arg("progress") = py::none());
  m.attr("EXIT_CANCELLED") = app::kExitCancelled;
}
