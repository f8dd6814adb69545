#include "artrack/core/planar.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "artrack/core/absolute_orientation.hpp"
#include "artrack/core/metrics.hpp"
#include "homography.hpp"

namespace artrack {

namespace {

// Two refined solutions closer than this (radians, 0.11 degrees) are one minimum: OI stops on
// planar targets when the rotation still to come is below 1e-4 rad, so two runs into the same
// minimum end well within this.
constexpr double kSameMinimumRad = 2e-3;

// Points this far from a plane (relative to their spread) are still treated as coplanar:
// real boards are never exactly flat.
constexpr double kPlanarAcceptTolerance = 1e-3;

using Mat2 = Eigen::Matrix2d;
using Mat32 = Eigen::Matrix<double, 3, 2>;

// The least-squares homography (homography.hpp), and not a singular one.
bool homography(std::span<const Vec2> plane, std::span<const Vec2> image, Mat3& h) {
  return detail::least_squares_homography(plane, image, &h) && std::abs(h.determinant()) > 1e-12;
}

}  // namespace

PoseResult planar_pose(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                       const PlanarOptions& options) {
  CheckedPoints points;
  PoseResult result;
  result.method = options.refine_with_oi ? Method::planar_oi : Method::planar;
  result.status = check_points(object, image_normalized, &points, &result.message);
  if (result.status != Status::ok) return result;
  return planar_pose(points, options);
}

// Long (about 160 lines): the closed form of both minima reads best as one derivation in the
// plane frame, its quantities named as in the comments; the refinement follows it.
PoseResult planar_pose(const CheckedPoints& points, const PlanarOptions& options) {
  const std::span<const Vec3> object = points.object;
  const std::span<const Vec2> image_normalized = points.image;
  PoseResult result;
  result.method = options.refine_with_oi ? Method::planar_oi : Method::planar;
  if (!options.is_valid()) {
    result.status = Status::invalid_input;
    result.message = "invalid planar options";
    return result;
  }
  const GeometryInfo& info = points.geometry;
  if (info.planarity > kPlanarAcceptTolerance) {
    result.status = Status::degenerate;
    result.message = "object points are not coplanar: use posit or npl";
    return result;
  }
  const int n = static_cast<int>(object.size());
  // Plane frame: origin at the centroid, z along the normal, unit-RMS scale.
  Mat3 plane_axes;  // rows: e1, e2, normal (object -> plane rotation)
  {
    Vec3 e1 = Vec3::Zero();
    for (const Vec3& p : object) {
      const Vec3 d = (p - info.centroid) - (p - info.centroid).dot(info.normal) * info.normal;
      if (d.squaredNorm() > e1.squaredNorm()) e1 = d;
    }
    e1.normalize();
    plane_axes.row(0) = e1.transpose();
    plane_axes.row(1) = info.normal.cross(e1).transpose();
    plane_axes.row(2) = info.normal.transpose();
  }
  std::array<Vec2, 64> plane_fixed;
  std::vector<Vec2> plane_dynamic;
  std::span<Vec2> plane;
  if (n <= 64) {
    plane = std::span<Vec2>(plane_fixed.data(), n);
  } else {
    plane_dynamic.resize(n);
    plane = plane_dynamic;
  }
  double rms = 0;
  for (int i = 0; i < n; ++i) {
    plane[i] = (plane_axes * (object[i] - info.centroid)).head<2>();
    rms += plane[i].squaredNorm();
  }
  rms = std::sqrt(rms / n);
  for (Vec2& p : plane) p /= rms;
  std::vector<Vec3> plane3(n);
  for (int i = 0; i < n; ++i) plane3[i] = Vec3(plane[i].x(), plane[i].y(), 0.0);

  Mat3 h;
  if (!homography(plane, image_normalized, h)) {
    result.status = Status::degenerate;
    result.message = "no homography: the points are (nearly) collinear in the plane or image";
    return result;
  }
  // Image of the plane origin and the Jacobian of the homography there.
  const Vec2 v(h(0, 2), h(1, 2));  // h22 = 1
  Mat2 jac;
  jac << h(0, 0) - h(2, 0) * v.x(), h(0, 1) - h(2, 1) * v.x(), h(1, 0) - h(2, 0) * v.y(),
      h(1, 1) - h(2, 1) * v.y();
  // Rv turns the optical axis onto the ray of v.
  const Vec3 ray = Vec3(v.x(), v.y(), 1.0).normalized();
  const Mat3 rv = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), ray).toRotationMatrix();
  Eigen::Matrix<double, 2, 3> proj;
  proj << 1, 0, -v.x(), 0, 1, -v.y();
  const Mat2 b = proj * rv.leftCols<2>();
  const Mat2 a = b.inverse() * jac;
  // Largest singular value of A in closed form.
  const Mat2 ata = a.transpose() * a;
  const double tr = ata.trace(), det = ata.determinant();
  const double gamma = std::sqrt(0.5 * (tr + std::sqrt(std::max(0.0, tr * tr - 4 * det))));
  if (!(gamma > 0) || !std::isfinite(gamma)) {
    result.status = Status::degenerate;
    result.message = "degenerate homography Jacobian";
    return result;
  }
  const Mat2 r22 = a / gamma;
  // Complete [r22; b^T] to orthonormal columns: b0^2 = 1 - |c1|^2, b1^2 = 1 - |c2|^2,
  // b0 b1 = -c1.c2; the sign of b is the two-fold ambiguity.
  const double b0sq = std::max(0.0, 1 - r22.col(0).squaredNorm());
  const double b1sq = std::max(0.0, 1 - r22.col(1).squaredNorm());
  const double cross = -r22.col(0).dot(r22.col(1));
  const double b0 = std::sqrt(b0sq);
  const double b1 = (cross >= 0 ? 1.0 : -1.0) * std::sqrt(b1sq);
  std::array<PoseResult, 2> solutions;  // the two minima
  for (int s = 0; s < 2; ++s) {
    const double sign = s == 0 ? 1.0 : -1.0;
    Mat32 cols;
    cols << r22(0, 0), r22(0, 1), r22(1, 0), r22(1, 1), sign * b0, sign * b1;
    Mat3 local;
    local.col(0) = cols.col(0);
    local.col(1) = cols.col(1);
    local.col(2) = cols.col(0).cross(cols.col(1));
    // cam_from_plane rotation; re-orthonormalize (b from clamped square roots).
    const Mat3 r = nearest_rotation(rv * local);
    // Translation in unit-RMS plane units, then back to object units.
    const Vec3 t_scaled = translation_from_projections(r, plane3, image_normalized);
    const Pose cam_from_plane(r, t_scaled * rms);
    const Pose plane_from_object(plane_axes, -plane_axes * info.centroid);
    PoseResult& out = solutions[s];
    out.cam_from_object = cam_from_plane * plane_from_object;
    out.status = Status::ok;
    out.points_used = n;
  }
  for (PoseResult& out : solutions) {
    if (options.refine_with_oi && out.cam_from_object.is_finite()) {
      // Each minimum is refined near its own start by plain OI: OI's acceleration for planar
      // targets (OiOptions::accelerate) follows the valley between the two minima, and where the
      // second start has no basin of its own it would carry it towards the first (a few noisy
      // tag views in a thousand then keep no minimum near the truth); the better one is then
      // converged fully, below.
      OiOptions within_basin = options.oi;
      within_basin.accelerate = false;
      const PoseResult refined = oi_refine(points, out.cam_from_object, within_basin);
      if (refined.cam_from_object.is_finite() &&
          (refined.ok() || refined.status == Status::not_converged)) {
        out.cam_from_object = refined.cam_from_object;
        out.iterations = refined.iterations;
        out.objective = refined.objective;
      }
    }
    finish_result(out, object, image_normalized);
  }
  // Best first by image residual; non-ok solutions last.
  auto rank = [](const PoseResult& r) {
    return r.ok() ? r.residual_rms : std::numeric_limits<double>::infinity();
  };
  if (rank(solutions[1]) < rank(solutions[0])) std::swap(solutions[0], solutions[1]);
  for (PoseResult& out : solutions) out.method = result.method;
  if (!solutions[0].ok()) {
    // Neither minimum passed (both non-ok): the better pose, not converged.
    result = solutions[0];
    result.status = Status::not_converged;
    return result;
  }
  if (options.refine_with_oi && options.oi.accelerate) {
    // The better minimum converged fully (plain OI's objective rule can stop degrees short in
    // the flat valley), without extrapolating towards the other one.
    OiOptions polish = options.oi;
    polish.rival_rotation = &solutions[1].cam_from_object.rotation;
    const PoseResult refined = oi_refine(points, solutions[0].cam_from_object, polish);
    if (refined.cam_from_object.is_finite() &&
        (refined.ok() || refined.status == Status::not_converged)) {
      PoseResult polished = solutions[0];
      polished.cam_from_object = refined.cam_from_object;
      polished.iterations += refined.iterations;
      polished.objective = refined.objective;
      finish_result(polished, object, image_normalized);
      if (polished.ok()) solutions[0] = polished;
    }
  }
  if (options.refine_reprojection) {
    // Each minimum ends at the reprojection-error minimum of its own basin (reprojection.hpp):
    // after OI's polish, which would otherwise move it back to OI's objective. Both are
    // refined so that they are ranked by the residual they reach.
    // Each minimum is refined within its own basin: a step that carries it more than half way
    // towards the other one (where the image error has no minimum of its own there, or LM
    // wanders along the valley between them) is not taken, so both sides of the ambiguity
    // stay for the tracker's choice by continuity (Planar.OneOfTheTwoMinimaIsTheTruePoseUnderNoise).
    const double between =
        solutions[0].ok() && solutions[1].ok()
            ? rotation_error_rad(solutions[0].cam_from_object.rotation,
                                 solutions[1].cam_from_object.rotation)
            : std::numeric_limits<double>::infinity();
    for (PoseResult& out : solutions) {
      if (!out.ok()) continue;
      const PoseResult refined = reprojection_refine(points, out.cam_from_object, options.reprojection);
      if (refined.ok() && refined.residual_rms <= out.residual_rms &&
          rotation_error_rad(refined.cam_from_object.rotation, out.cam_from_object.rotation) <
              0.5 * between) {
        out.cam_from_object = refined.cam_from_object;
        out.iterations += refined.iterations;
        finish_result(out, object, image_normalized);
      }
    }
    if (solutions[1].ok() && solutions[1].residual_rms < solutions[0].residual_rms)
      std::swap(solutions[0], solutions[1]);
  }
  result = solutions[0];
  // Near a fronto-parallel view the second start is no minimum of its own: refined, it reaches
  // the first one (the plain steps follow the objective across the flat valley), and it is no
  // alternative.
  if (solutions[1].ok() && rotation_error_rad(solutions[0].cam_from_object.rotation,
                                              solutions[1].cam_from_object.rotation) >
                               kSameMinimumRad)
    result.alternatives.push_back(solutions[1]);
  return result;
}

}  // namespace artrack
