#include "artrack/core/pose_result.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "artrack/core/metrics.hpp"

namespace artrack {

GeometryInfo classify_points(std::span<const Vec3> object) {
  GeometryInfo info;
  if (object.empty()) return info;
  for (const Vec3& p : object) info.centroid += p;
  info.centroid /= static_cast<double>(object.size());
  Mat3 scatter = Mat3::Zero();
  for (const Vec3& p : object) scatter += (p - info.centroid) * (p - info.centroid).transpose();
  // Closed-form 3x3 eigen-decomposition: this check runs before every solve, and the smallest
  // eigenvalue's vector (the plane normal) is accurate whenever it is well separated, which is
  // exactly when the points are (nearly) coplanar.
  Eigen::SelfAdjointEigenSolver<Mat3> eigen;
  eigen.computeDirect(scatter);
  const Vec3 ev = eigen.eigenvalues().cwiseMax(0.0);  // ascending
  const Vec3 s(std::sqrt(ev(2)), std::sqrt(ev(1)), std::sqrt(ev(0)));
  info.normal = eigen.eigenvectors().col(0);
  const double scale = s(0);
  if (!(scale > 1e-300)) {
    info.geometry = PointGeometry::coincident;
    return info;
  }
  info.planarity = s(2) / scale;
  if (s(1) <= kCollinearTolerance * scale)
    info.geometry = PointGeometry::collinear;
  else if (s(2) <= kCoplanarTolerance * scale)
    info.geometry = PointGeometry::coplanar;
  else
    info.geometry = PointGeometry::general;
  return info;
}

namespace {

Status check(std::span<const Vec3> object, std::span<const Vec2> image, int min_points,
             GeometryInfo* geometry, const char** message) {
  if (object.size() != image.size()) {
    *message = "object_points and image_points differ in length";
    return Status::invalid_input;
  }
  if (static_cast<int>(object.size()) < min_points) {
    *message = min_points == 4 ? "needs at least 4 points" : "too few points for this method";
    return Status::too_few;
  }
  for (size_t i = 0; i < object.size(); ++i) {
    if (!object[i].allFinite()) {
      *message = "object point is not finite (NaN or inf)";
      return Status::invalid_input;
    }
    if (!image[i].allFinite()) {
      *message = "image point is not finite (NaN or inf)";
      return Status::invalid_input;
    }
  }
  const GeometryInfo info = classify_points(object);
  *geometry = info;
  if (info.geometry == PointGeometry::coincident) {
    *message = "all object points are equal";
    return Status::degenerate;
  }
  if (info.geometry == PointGeometry::collinear) {
    *message = "object points are collinear: the rotation about their line is undetermined";
    return Status::degenerate;
  }
  *message = "";
  return Status::ok;
}

}  // namespace

Status check_correspondences(std::span<const Vec3> object, std::span<const Vec2> image,
                             int min_points, const char** message) {
  GeometryInfo geometry;
  return check(object, image, min_points, &geometry, message);
}

Status check_points(std::span<const Vec3> object, std::span<const Vec2> image,
                    CheckedPoints* checked, const char** message) {
  checked->object = object;
  checked->image = image;
  return check(object, image, 4, &checked->geometry, message);
}

bool implausible_residual(double residual_rms, std::span<const Vec2> image_normalized) {
  if (image_normalized.empty()) return false;
  Vec2 mean = Vec2::Zero();
  for (const Vec2& x : image_normalized) mean += x;
  mean /= static_cast<double>(image_normalized.size());
  double spread = 0;
  for (const Vec2& x : image_normalized) spread += (x - mean).squaredNorm();
  spread = std::sqrt(spread / static_cast<double>(image_normalized.size()));
  return !(residual_rms <= kImplausibleResidualShare * spread);
}

void finish_result(PoseResult& result, std::span<const Vec3> object,
                   std::span<const Vec2> image_normalized) {
  if (!result.cam_from_object.is_finite()) {
    if (result.ok()) {
      result.status = Status::not_converged;
      result.message = "solver produced a non-finite pose";
    }
    return;
  }
  result.residual_rms =
      reprojection_rms_normalized(result.cam_from_object, object, image_normalized);
  if (result.ok() && !all_in_front(result.cam_from_object, object)) {
    result.status = Status::not_converged;
    result.message = "solution places points behind the camera";
  } else if (result.ok() && implausible_residual(result.residual_rms, image_normalized)) {
    result.status = Status::not_converged;
    result.message = "solution does not explain the image (residual far above any noise level)";
  }
}

}  // namespace artrack
