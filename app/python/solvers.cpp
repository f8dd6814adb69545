// The Python module's solvers: solve() (every method, points or lines, the CLI's options),
// the single-method functions (posit, npl, oi, planar, nll), match_points and solve_json, on
// numpy arrays. One function each, bound by bind_solvers; module.cpp's conventions hold.
#include <sstream>
#include <string>
#include <vector>

#include "artrack/core/correspondence.hpp"
#include "artrack/core/nll.hpp"
#include "bindings.hpp"
#include "pipeline/solve_json.hpp"

namespace artrack::python {

namespace {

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

PyPose solve_py(const py::object& object_in, const py::object& image_in, const py::object& camera,
                const py::object& method, const py::kwargs& options) {
  const Array object = real_array(object_in, "object");
  const Array image = real_array(image_in, "image");
  return solve_any(object, image, camera_arg(camera), value_as<std::string>(method, "method"),
                   options);
}

PyPose posit_py(const py::object& object_in, const py::object& image_in, const py::object& camera,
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
}

PyPose npl_py(const py::object& object_in, const py::object& image_in, const py::object& camera,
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
}

PyPose oi_py(const py::object& object_in, const py::object& image_in, const py::object& camera,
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
}

py::tuple planar_py(const py::object& object_in, const py::object& image_in,
                    const py::object& camera, const py::object& refine_in) {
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
}

PyPose nll_py(const py::object& object_lines_in, const py::object& image_lines_in,
              const py::object& camera, const py::object& refine_in) {
  const bool refine = value_as<bool>(refine_in, "refine");
  const Array object_lines = real_array(object_lines_in, "object_lines");
  const Array image_lines = real_array(image_lines_in, "image_lines");
  return solve_any(object_lines, image_lines, camera_arg(camera), refine ? "nll+oi" : "nll",
                   py::dict());
}

PyPose match_points_py(const py::object& object_in, const py::object& image_in,
                       const py::object& camera, const py::object& prior,
                       const py::object& gate_px_in, const py::object& confirm_in) {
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
}

py::tuple solve_json_py(const py::object& text_in) {
  const auto text = value_as<std::string>(text_in, "text");
  std::ostringstream out, err;
  const int code = app::run_solve(text, "solve_json", out, err);
  return py::make_tuple(code, out.str(), err.str());
}

}  // namespace

void bind_solvers(py::module_& m) {
  def_function(
      m, "solve", &solve_py,
      "Pose from points (object N x 3, image N x 2) or lines (N x 6 and N x 4: two points each) "
      "by any method; keyword options as in `artrack solve`'s \"options\" (max_iterations, "
      "posit_stop, posit_epsilon, oi_weighting, oi_tolerance, assumed_noise_px, noise_px, "
      "npl_max_linear_points).",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("method") = "auto");

  def_function(
      m, "posit", &posit_py,
      "POSIT (DeMenthon & Davis): >= 4 non-coplanar points; warm_start: a previous pose.",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("warm_start") = py::none(), py::arg("max_iterations") = 100,
      py::arg("stop") = "epsilon", py::arg("epsilon") = 1e-9);

  def_function(
      m, "npl", &npl_py,
      "NPL (Ansar & Daniilidis): linear pose from >= 4 points, coplanar or not; with "
      "assumed_noise_px the predicted error of sec. 3.2.",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("assumed_noise_px") = 0.0, py::arg("max_linear_points") = 8);

  def_function(
      m, "oi", &oi_py,
      "Orthogonal iteration (Lu, Hager & Mjolsness) from its weak-perspective start or from "
      "`initial` (a result or (R, t)).",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("initial") = py::none(), py::arg("weighting") = "depth",
      py::arg("max_iterations") = 100, py::arg("tolerance") = 1e-3);

  def_function(
      m, "planar", &planar_py,
      "Planar pose, both minima of the two-fold ambiguity: (best, [solutions best first]).",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("refine") = false);

  def_function(
      m, "nll", &nll_py,
      "NLL (Ansar & Daniilidis): pose from >= 4 lines; object_lines N x 6 (two 3D points "
      "each), image_lines N x 4 (two image points each); refine: OI on the lines.",
      py::arg("object_lines"), py::arg("image_lines"), py::arg("camera") = py::none(),
      py::arg("refine") = false);

  def_function(
      m, "match_points", &match_points_py,
      "Unlabeled image points (spurious ones allowed) matched to the model by the minimum POS "
      "deformation (DeMenthon & Davis sec. 12); result.assignment[i] is model point i's image "
      "index.",
      py::arg("object"), py::arg("image"), py::arg("camera") = py::none(),
      py::arg("prior") = py::none(), py::arg("gate_px") = 0.0, py::arg("confirm") = 5);

  def_function(
      m, "solve_json", &solve_json_py,
      "`artrack solve` on a JSON document: (exit code, stdout, stderr).", py::arg("text"));
}

}  // namespace artrack::python
