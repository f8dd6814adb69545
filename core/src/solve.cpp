#include "artrack/core/solve.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "artrack/core/metrics.hpp"

namespace artrack {

std::optional<Method> method_from_string(std::string_view name) {
  if (name == "posit") return Method::posit;
  if (name == "posit+oi") return Method::posit_oi;
  if (name == "npl") return Method::npl;
  if (name == "npl+oi") return Method::npl_oi;
  if (name == "oi") return Method::oi;
  if (name == "planar") return Method::planar;
  if (name == "planar+oi") return Method::planar_oi;
  if (name == "nll") return Method::nll;
  if (name == "nll+oi") return Method::nll_oi;
  if (name == "auto") return Method::automatic;
  return std::nullopt;
}

std::string_view to_string(Method method) {
  switch (method) {
    case Method::posit:
      return "posit";
    case Method::posit_oi:
      return "posit+oi";
    case Method::npl:
      return "npl";
    case Method::npl_oi:
      return "npl+oi";
    case Method::oi:
      return "oi";
    case Method::planar:
      return "planar";
    case Method::planar_oi:
      return "planar+oi";
    case Method::nll:
      return "nll";
    case Method::nll_oi:
      return "nll+oi";
    case Method::automatic:
      return "auto";
  }
  return "auto";
}

namespace {

// Refines a linear/closed-form start with OI and keeps the start's diagnostics.
PoseResult refine(const PoseResult& start, std::span<const Vec3> object,
                  std::span<const Vec2> image, const OiOptions& options) {
  if (!start.cam_from_object.is_finite()) return start;
  if (!start.ok() && start.status != Status::not_converged) return start;
  PoseResult refined = oi_refine(object, image, start.cam_from_object, options);
  refined.iterations += start.iterations;
  refined.deformation = start.deformation;
  refined.predicted_error = start.predicted_error;
  refined.points_used = std::max(refined.points_used, start.points_used);
  if (refined.ok() && !start.ok()) refined.message = start.message;  // say where it started
  return refined;
}

double relative_depth_range(const Pose& cam_from_object, std::span<const Vec3> object) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Vec3& p : object) {
    const double z = (cam_from_object * p).z();
    lo = std::min(lo, z);
    hi = std::max(hi, z);
  }
  return lo > 0 ? (hi - lo) / lo : std::numeric_limits<double>::infinity();
}

SolveResult solve_planar(std::span<const Vec3> object, std::span<const Vec2> image,
                         const SolveOptions& options, bool with_oi, Method method) {
  PlanarOptions planar_options = options.planar;
  planar_options.refine_with_oi = with_oi;
  planar_options.oi = options.oi;
  const PlanarResult planar = planar_pose(object, image, planar_options);
  SolveResult out;
  out.method_used = method;
  if (planar.status != Status::ok) {
    out.best.status = planar.status;
    out.best.message = planar.message;
    if (planar.solutions[0].cam_from_object.is_finite() && planar.status == Status::not_converged)
      out.best = planar.solutions[0];
    return out;
  }
  out.best = planar.solutions[0];
  if (planar.count == 2) out.alternative = planar.solutions[1];
  return out;
}

}  // namespace

SolveResult solve(Method method, std::span<const Vec3> object,
                  std::span<const Vec2> image_normalized, const SolveOptions& options) {
  SolveResult out;
  out.method_used = method;
  {
    const char* message = "";
    const Status status = check_correspondences(object, image_normalized, 4, &message);
    if (status != Status::ok) {
      out.best.status = status;
      out.best.message = message;
      return out;
    }
  }
  switch (method) {
    case Method::posit:
      out.best = posit(object, image_normalized, options.posit);
      return out;
    case Method::posit_oi:
      out.best = refine(posit(object, image_normalized, options.posit), object, image_normalized,
                        options.oi);
      return out;
    case Method::npl:
      out.best = npl(object, image_normalized, options.npl);
      return out;
    case Method::npl_oi:
      out.best =
          refine(npl(object, image_normalized, options.npl), object, image_normalized, options.oi);
      return out;
    case Method::oi:
      out.best = oi(object, image_normalized, options.oi);
      return out;
    case Method::planar:
      return solve_planar(object, image_normalized, options, false, method);
    case Method::planar_oi:
      return solve_planar(object, image_normalized, options, true, method);
    case Method::nll:
    case Method::nll_oi:
      out.best.status = Status::invalid_input;
      out.best.message = "nll and nll+oi solve line problems (object_lines, image_lines)";
      return out;
    case Method::automatic:
      break;
  }
  // auto: by geometry. Coplanar -> planar+oi (both minima). Otherwise POSIT when it converges
  // to an object-like pose (depth range small against the distance): the fast path. Where it
  // does not, no single start is safe (POSIT lands wrong on wide depth ranges, NPL's linear
  // step loses accuracy on small distant objects, and OI from weak perspective can settle in a
  // wrong minimum with few points), so each start is refined by OI and the pose with the
  // smallest image residual wins.
  const GeometryInfo info = classify_points(object);
  if (info.planarity <= 1e-3) {
    SolveResult planar = solve_planar(object, image_normalized, options, true, Method::planar_oi);
    if (planar.best.ok()) return planar;
  }
  PoseResult posit_start;
  if (info.geometry == PointGeometry::general) {
    posit_start = posit(object, image_normalized, options.posit);
    if (posit_start.ok() && relative_depth_range(posit_start.cam_from_object, object) <=
                                options.auto_max_relative_depth_range) {
      out.best = refine(posit_start, object, image_normalized, options.oi);
      out.method_used = Method::posit_oi;
      if (out.best.ok()) return out;
    }
  }
  auto better = [](const PoseResult& a, const PoseResult& b) {
    if (a.ok() != b.ok()) return a.ok();
    return a.residual_rms < b.residual_rms;
  };
  out.best =
      refine(npl(object, image_normalized, options.npl), object, image_normalized, options.oi);
  out.method_used = Method::npl_oi;
  if (posit_start.cam_from_object.is_finite() &&
      all_in_front(posit_start.cam_from_object, object)) {
    PoseResult candidate = refine(posit_start, object, image_normalized, options.oi);
    if (better(candidate, out.best)) {
      out.best = candidate;
      out.method_used = Method::posit_oi;
    }
  }
  PoseResult from_weak_perspective = oi(object, image_normalized, options.oi);
  if (better(from_weak_perspective, out.best)) {
    out.best = from_weak_perspective;
    out.method_used = Method::oi;
  }
  return out;
}

SolveResult solve_lines(Method method, std::span<const ObjectLine> object,
                        std::span<const ImageLine> image_normalized, const SolveOptions& options) {
  SolveResult out;
  out.method_used = method == Method::automatic ? Method::nll_oi : method;
  if (method != Method::nll && method != Method::nll_oi && method != Method::automatic) {
    out.best.status = Status::invalid_input;
    out.best.message = "line problems take nll, nll+oi or auto";
    return out;
  }
  out.best = nll(object, image_normalized);
  if (out.method_used == Method::nll_oi && out.best.cam_from_object.is_finite() &&
      (out.best.ok() || out.best.status == Status::not_converged)) {
    const PoseResult refined =
        nll_refine(object, image_normalized, out.best.cam_from_object, options.oi);
    if (refined.cam_from_object.is_finite()) out.best = refined;
  }
  // A pose whose lines residual is a large share of the image lines' own spread explains
  // nothing (random lines came back "ok" at 312 px RMS): as finish_result does for points.
  if (out.best.ok()) {
    std::vector<Vec2> ends;
    for (const ImageLine& l : image_normalized) ends.push_back(l.a), ends.push_back(l.b);
    if (implausible_residual(line_residual_rms(out.best.cam_from_object, object, image_normalized),
                             ends)) {
      out.best.status = Status::not_converged;
      out.best.message = "the pose explains none of the lines (residual far above any noise)";
    }
  }
  // Sec. 3.1: the predicted error of the linear solution at the assumed noise (n >= 5 lines).
  if (options.npl.assumed_noise > 0 && object.size() >= 5) {
    const NllSensitivity s =
        nll_sensitivity(object, image_normalized, options.npl.assumed_noise, 2.0);
    if (s.ok) out.best.predicted_error = s.predicted;
  }
  return out;
}

}  // namespace artrack
