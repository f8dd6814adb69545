#include "artrack/core/solve.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "artrack/core/metrics.hpp"
#include "artrack/core/option_checks.hpp"

namespace artrack {

bool CovarianceOptions::is_valid(std::string* why) const {
  if (!(noise >= 0 && std::isfinite(noise)))
    return detail::option_fails(why, "noise", "finite and >= 0", noise);
  return true;
}

bool SolveOptions::is_valid(std::string* why) const {
  // A part's reason, prefixed by the part ("posit.", "oi.", ...).
  const auto part = [why](const char* name, bool ok) {
    if (!ok && why) *why = std::string(name) + "." + *why;
    return ok;
  };
  if (!part("posit", posit.is_valid(why)) || !part("npl", npl.is_valid(why)) ||
      !part("oi", oi.is_valid(why)) || !part("planar", planar.is_valid(why)) ||
      !part("covariance", covariance.is_valid(why)))
    return false;
  if (!(auto_max_relative_depth_range > 0 && std::isfinite(auto_max_relative_depth_range)))
    return detail::option_fails(why, "auto_max_relative_depth_range", "finite and > 0",
                                auto_max_relative_depth_range);
  return true;
}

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
PoseResult refine(const PoseResult& start, const CheckedPoints& points, const OiOptions& options,
                  Method method) {
  if (!start.cam_from_object.is_finite()) return start;
  if (!start.ok() && start.status != Status::not_converged) return start;
  PoseResult refined = oi_refine(points, start.cam_from_object, options);
  refined.method = method;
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

PoseResult solve_planar(const CheckedPoints& points, const SolveOptions& options, bool with_oi) {
  PlanarOptions planar_options = options.planar;
  planar_options.refine_with_oi = with_oi;
  planar_options.oi = options.oi;
  return planar_pose(points, planar_options);
}

// The covariance of an ok result at the stated noise, or at the noise its residual shows.
void attach_covariance(PoseResult& r, std::span<const Vec3> object,
                       std::span<const Vec2> image_normalized, const CovarianceOptions& options) {
  if (!r.ok()) return;
  double sigma = options.noise;
  if (!(sigma > 0)) {
    // The residual in the covariance's units: pixels through the camera (the observed pixel
    // is recovered from its undistorted normalized position), else normalized units.
    std::vector<Vec2> image(image_normalized.begin(), image_normalized.end());
    double residual = reprojection_rms_normalized(r.cam_from_object, object, image);
    if (options.camera) {
      for (Vec2& x : image) x = options.camera->pixel_from_normalized(x);
      residual = reprojection_rms_px(*options.camera, r.cam_from_object, object, image);
    }
    // An exact fit (noise-free points, a residual at rounding level against the points'
    // spread) says nothing of the noise: no covariance unless one is stated.
    Vec2 mean = Vec2::Zero();
    for (const Vec2& x : image) mean += x / static_cast<double>(image.size());
    double spread = 0;
    for (const Vec2& x : image) spread = std::max(spread, (x - mean).norm());
    if (!(residual > 1e-9 * spread)) return;
    sigma = noise_from_residual(residual, object.size());
  }
  const auto c = options.camera
                     ? pose_covariance_px(*options.camera, r.cam_from_object, object, sigma)
                     : pose_covariance(r.cam_from_object, object, sigma);
  if (!c) return;
  r.covariance = *c;
  r.covariance_noise = sigma;
}

PoseResult solve_points(Method method, std::span<const Vec3> object,
                        std::span<const Vec2> image_normalized, const SolveOptions& options) {
  PoseResult out;
  out.method = method;
  CheckedPoints points;
  out.status = check_points(object, image_normalized, &points, &out.message);
  if (out.status != Status::ok) return out;
  const auto as = [method](PoseResult r) {
    r.method = method;
    return r;
  };
  switch (method) {
    case Method::posit:
      return posit(object, image_normalized, options.posit);
    case Method::posit_oi:
      return refine(posit(object, image_normalized, options.posit), points, options.oi, method);
    case Method::npl:
      return npl(points, options.npl);
    case Method::npl_oi:
      return refine(npl(points, options.npl), points, options.oi, method);
    case Method::oi:
      return oi(points, options.oi);
    case Method::planar:
      return as(solve_planar(points, options, false));
    case Method::planar_oi:
      return as(solve_planar(points, options, true));
    case Method::nll:
    case Method::nll_oi:
      out.status = Status::invalid_input;
      out.message = "nll and nll+oi solve line problems (object_lines, image_lines)";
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
  const GeometryInfo& info = points.geometry;
  if (info.planarity <= 1e-3) {
    PoseResult planar = solve_planar(points, options, true);
    if (planar.ok()) return planar;
  }
  PoseResult posit_start;
  if (info.geometry == PointGeometry::general) {
    posit_start = posit(object, image_normalized, options.posit);
    if (posit_start.ok() && relative_depth_range(posit_start.cam_from_object, object) <=
                                options.auto_max_relative_depth_range) {
      out = refine(posit_start, points, options.oi, Method::posit_oi);
      if (out.ok()) return out;
    }
  }
  auto better = [](const PoseResult& a, const PoseResult& b) {
    if (a.ok() != b.ok()) return a.ok();
    return a.residual_rms < b.residual_rms;
  };
  out = refine(npl(points, options.npl), points, options.oi, Method::npl_oi);
  if (posit_start.cam_from_object.is_finite() &&
      all_in_front(posit_start.cam_from_object, object)) {
    PoseResult candidate = refine(posit_start, points, options.oi, Method::posit_oi);
    if (better(candidate, out)) out = candidate;
  }
  PoseResult from_weak_perspective = oi(points, options.oi);
  if (better(from_weak_perspective, out)) out = from_weak_perspective;
  return out;
}

}  // namespace

PoseResult solve(Method method, std::span<const Vec3> object,
                 std::span<const Vec2> image_normalized, const SolveOptions& options) {
  PoseResult out = solve_points(method, object, image_normalized, options);
  attach_covariance(out, object, image_normalized, options.covariance);
  for (PoseResult& other : out.alternatives)
    attach_covariance(other, object, image_normalized, options.covariance);
  return out;
}

PoseResult solve_lines(Method method, std::span<const ObjectLine> object,
                       std::span<const ImageLine> image_normalized, const SolveOptions& options) {
  const Method used = method == Method::automatic ? Method::nll_oi : method;
  PoseResult out;
  out.method = used;
  if (method != Method::nll && method != Method::nll_oi && method != Method::automatic) {
    out.status = Status::invalid_input;
    out.message = "line problems take nll, nll+oi or auto";
    return out;
  }
  CheckedLines lines;
  out.status = check_lines(object, image_normalized, &lines, &out.message);
  if (out.status != Status::ok) return out;
  out = nll(lines);
  if (used == Method::nll_oi && out.cam_from_object.is_finite() &&
      (out.ok() || out.status == Status::not_converged)) {
    const PoseResult refined = nll_refine(lines, out.cam_from_object, options.oi);
    if (refined.cam_from_object.is_finite()) out = refined;
  }
  out.method = used;
  // A pose whose lines residual is a large share of the image lines' own spread explains
  // nothing (random lines came back "ok" at 312 px RMS): as finish_result does for points.
  if (out.ok()) {
    std::vector<Vec2> ends;
    for (const ImageLine& l : image_normalized) ends.push_back(l.a), ends.push_back(l.b);
    if (implausible_residual(line_residual_rms(out.cam_from_object, object, image_normalized),
                             ends)) {
      out.status = Status::not_converged;
      out.message = "the pose explains none of the lines (residual far above any noise)";
    }
  }
  // Sec. 3.1: the predicted error of the linear solution at the assumed noise (n >= 5 lines).
  if (options.npl.assumed_noise > 0 && object.size() >= 5) {
    const NllSensitivity s =
        nll_sensitivity(object, image_normalized, options.npl.assumed_noise, 2.0);
    if (s.ok) out.predicted_error = s.predicted;
  }
  return out;
}

}  // namespace artrack
