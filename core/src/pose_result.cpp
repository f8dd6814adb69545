#include "artrack/core/pose_result.hpp"

#include <Eigen/SVD>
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
  Eigen::JacobiSVD<Mat3> svd(scatter, Eigen::ComputeFullU);
  // Singular values of the scatter are squares of those of the centred points.
  const Vec3 s = svd.singularValues().cwiseMax(0.0).cwiseSqrt();
  info.normal = svd.matrixU().col(2);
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

Status check_correspondences(std::span<const Vec3> object, std::span<const Vec2> image,
                             int min_points, const char** message) {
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

void finish_result(PoseResult& result, std::span<const Vec3> object,
                   std::span<const Vec2> image_normalized) {
  if (!result.cam_from_object.is_finite()) {
    if (result.ok()) {
      result.status = Status::not_converged;
      result.message = "solver produced a non-finite pose";
    }
    return;
  }
  result.residual_rms = reprojection_rms_normalized(result.cam_from_object, object,
                                                    image_normalized);
  if (result.ok() && !all_in_front(result.cam_from_object, object)) {
    result.status = Status::not_converged;
    result.message = "solution places points behind the camera";
  }
}

}  // namespace artrack
