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

#include <exception>
#include <sstream>
#include <string>
#include <vector>

#include "artrack/core/correspondence.hpp"
#include "artrack/core/nll.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/render/gl_context.hpp"
#include "bindings.hpp"
#include "pipeline/data_dir.hpp"
#include "pipeline/solve_json.hpp"

namespace artrack::python {

void bind_frames(py::module_& m);  // frames.cpp

namespace {

// The bundled data, found from this module's own file when it is imported (data_dir.hpp).
std::string g_data_dir;

std::string module_data_dir() {
  static const char here = 0;  // any address inside this module
  Dl_info info{};
  if (dladdr(&here, &info) == 0 || info.dli_fname == nullptr) return "";
  return app::find_data_dir(info.dli_fname, ARTRACK_DATA_FROM_MODULE);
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

// The overlay pipeline in this process. Returns (exit code, messages, rows, timing JSON text,
// TUM files); the package's overlay() turns that into results or exceptions.
py::tuple run_overlay_py(const py::dict& args, const py::object& progress) {
  app::OverlayOptions o;
  o.data_dir = g_data_dir;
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
  if (args.contains("gl_backend") && !args["gl_backend"].is_none()) {
    const auto backend = render::gl_backend_from_string(std::string(py::str(args["gl_backend"])));
    if (!backend) throw py::value_error("gl_backend: must be osmesa or egl");
    o.gl_backend = *backend;
  }
  if (args.contains("frames") && !args["frames"].is_none()) {
    std::string error;
    if (!app::parse_frame_range(py::str(args["frames"]), &o.first_frame, &o.last_frame, &error))
      throw py::value_error(error.substr(2));  // "frames: ..." without the CLI's dashes
  }
  // A value of the wrong type is a TypeError naming the option (read_option).
  read_detector_options(args, &o.detector);
  read_option(args, "guided_detection", o.guide.enabled);
  read_option(args, "full_scan_every", o.guide.full_scan_every);
  read_option(args, "assumed_noise_px", o.assumed_noise_px);
  read_option(args, "draw_evidence", o.draw_evidence);
  read_option(args, "smooth", o.smooth);
  read_option(args, "smooth_lag", o.smooth_lag);
  read_option(args, "covariance", o.covariance);
  bool sequential = false;
  read_option(args, "sequential", sequential);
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
  for (const app::PoseRow& r : report.rows) rows.append(pose_row_dict(r));
  return py::make_tuple(code, log.str(), rows, report.timing_json, report.tum_files);
}
}  // namespace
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
  g_data_dir = module_data_dir();
  m.attr("_data_dir") = g_data_dir;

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

  def_function(
      m, "solve",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         const py::object& method, const py::kwargs& options) {
        const Array object = real_array(object_in, "object");
        const Array image = real_array(image_in, "image");
        return solve_any(object, image, camera_arg(camera), value_as<std::string>(method, "method"),
                         options);
      },
      "Pose from points (object N x 3, image N x 2) or lines (N x 6 and N x 4: two points each) "
      "by any method; keyword options as in `artrack solve`'s \"options\" (max_iterations, "
      "posit_stop, posit_epsilon, oi_weighting, oi_tolerance, assumed_noise_px, noise_px, "
      "npl_max_linear_points).",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("method") = "auto");

  def_function(
      m, "posit",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         const py::object& warm_start, const py::object& max_iterations_in,
         const py::object& stop_in, const py::object& epsilon_in) {
        const int max_iterations = value_as<int>(max_iterations_in, "max_iterations");
        const auto stop = value_as<std::string>(stop_in, "stop");
        const double epsilon = value_as<double>(epsilon_in, "epsilon");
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
        if (std::string why; !options.is_valid(&why)) throw py::value_error(why);
        return to_py(posit(obj, img, options), "posit", cam, &obj, &px);
      },
      "POSIT (DeMenthon & Davis): >= 4 non-coplanar points; warm_start: a previous pose.",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("warm_start") = py::none(), py::arg("max_iterations") = 100,
      py::arg("stop") = "epsilon", py::arg("epsilon") = 1e-9);

  def_function(
      m, "npl",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         const py::object& assumed_noise_in, const py::object& max_linear_points_in) {
        const double assumed_noise_px = value_as<double>(assumed_noise_in, "assumed_noise_px");
        const int max_linear_points = value_as<int>(max_linear_points_in, "max_linear_points");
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
        if (std::string why; !options.is_valid(&why)) throw py::value_error(why);
        return to_py(npl(obj, img, options), "npl", cam, &obj, &px);
      },
      "NPL (Ansar & Daniilidis): linear pose from >= 4 points, coplanar or not; with "
      "assumed_noise_px the predicted error of sec. 3.2.",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("assumed_noise_px") = 0.0, py::arg("max_linear_points") = 8);

  def_function(
      m, "oi",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         const py::object& initial, const py::object& weighting_in,
         const py::object& max_iterations_in, const py::object& tolerance_in) {
        const auto weighting = value_as<std::string>(weighting_in, "weighting");
        const int max_iterations = value_as<int>(max_iterations_in, "max_iterations");
        const double tolerance = value_as<double>(tolerance_in, "tolerance");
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
        if (std::string why; !options.is_valid(&why)) throw py::value_error(why);
        const PoseResult r = initial.is_none()
                                 ? oi(obj, img, options)
                                 : oi_refine(obj, img, pose_from(initial, "initial"), options);
        return to_py(r, "oi", cam, &obj, &px);
      },
      "Orthogonal iteration (Lu, Hager & Mjolsness) from its weak-perspective start or from "
      "`initial` (a result or (R, t)).",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("initial") = py::none(), py::arg("weighting") = "depth",
      py::arg("max_iterations") = 100, py::arg("tolerance") = 1e-3);

  def_function(
      m, "planar",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         const py::object& refine_in) {
        const bool refine = value_as<bool>(refine_in, "refine");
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
      "Planar pose, both minima of the two-fold ambiguity: (best, [solutions best first]).",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("refine") = false);

  def_function(
      m, "nll",
      [](const py::object& object_lines_in, const py::object& image_lines_in,
         const py::object& camera, const py::object& refine_in) {
        const bool refine = value_as<bool>(refine_in, "refine");
        const Array object_lines = real_array(object_lines_in, "object_lines");
        const Array image_lines = real_array(image_lines_in, "image_lines");
        return solve_any(object_lines, image_lines, camera_arg(camera), refine ? "nll+oi" : "nll",
                         py::dict());
      },
      "NLL (Ansar & Daniilidis): pose from >= 4 lines; object_lines N x 6 (two 3D points "
      "each), image_lines N x 4 (two image points each); refine: OI on the lines.",
      py::arg("object_lines"), py::arg("image_lines"), py::arg("camera") = py::none(),
      py::arg("refine") = false);

  def_function(
      m, "match_points",
      [](const py::object& object_in, const py::object& image_in, const py::object& camera,
         const py::object& prior, const py::object& gate_px_in, const py::object& confirm_in) {
        const double gate_px = value_as<double>(gate_px_in, "gate_px");
        const int confirm = value_as<int>(confirm_in, "confirm");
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
        if (std::string why; !options.is_valid(&why)) throw py::value_error(why);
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
      "Unlabeled image points (spurious ones allowed) matched to the model by the minimum POS "
      "deformation (DeMenthon & Davis sec. 12); result.assignment[i] is model point i's image "
      "index.",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("prior") = py::none(), py::arg("gate_px") = 0.0, py::arg("confirm") = 5);

  def_function(
      m, "solve_json",
      [](const py::object& text_in) {
        const auto text = value_as<std::string>(text_in, "text");
        std::ostringstream out, err;
        const int code = app::run_solve(text, "solve_json", out, err);
        return py::make_tuple(code, out.str(), err.str());
      },
      "`artrack solve` on a JSON document: (exit code, stdout, stderr).", py::arg("text"));

  def_function(m, "_run_overlay", &run_overlay_py,
               "The overlay pipeline (the package's overlay() calls it).", py::arg("args"),
               py::arg("progress") = py::none());
  m.attr("EXIT_CANCELLED") = app::kExitCancelled;

  bind_frames(m);
}
