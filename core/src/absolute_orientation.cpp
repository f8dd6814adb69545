#include "artrack/core/absolute_orientation.hpp"

#include <Eigen/SVD>
#include <cmath>

#include "artrack/core/pose_result.hpp"

namespace artrack {

Mat3 rotation_from_cross_covariance(const Mat3& cross_covariance) {
  // M = U S V^T; R = U V^T maximizes tr(R^T M) (paper 001 writes U^t M V = S, R = V U^t with its
  // M^T; the same thing). If det < 0 the best proper rotation flips the last singular vector.
  Eigen::JacobiSVD<Mat3> svd(cross_covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 u = svd.matrixU();
  const Mat3& v = svd.matrixV();
  if (u.determinant() * v.determinant() < 0) u.col(2) = -u.col(2);
  return u * v.transpose();
}

AbsoluteOrientationResult absolute_orientation(std::span<const Vec3> source,
                                               std::span<const Vec3> target,
                                               std::span<const double> weights) {
  AbsoluteOrientationResult result;
  if (source.size() != target.size() || (!weights.empty() && weights.size() != source.size())) {
    result.message = "point lists differ in length";
    return result;
  }
  if (source.size() < 3) {
    result.status = Status::too_few;
    result.message = "absolute orientation needs at least 3 points";
    return result;
  }
  double weight_sum = 0;
  Vec3 source_mean = Vec3::Zero(), target_mean = Vec3::Zero();
  for (size_t i = 0; i < source.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w >= 0) || !source[i].allFinite() || !target[i].allFinite()) {
      result.message = "non-finite point or negative weight";
      return result;
    }
    weight_sum += w;
    source_mean += w * source[i];
    target_mean += w * target[i];
  }
  if (!(weight_sum > 0)) {
    result.message = "weights sum to zero";
    return result;
  }
  source_mean /= weight_sum;
  target_mean /= weight_sum;
  Mat3 m = Mat3::Zero();
  for (size_t i = 0; i < source.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    m += w * (target[i] - target_mean) * (source[i] - source_mean).transpose();
  }
  // Collinear sources leave the rotation about their line undetermined.
  Eigen::JacobiSVD<Mat3> svd(m);
  const auto s = svd.singularValues();
  if (!(s(0) > 0) || s(1) <= kCollinearTolerance * s(0)) {
    result.status = Status::degenerate;
    result.message = "points are collinear or coincident";
    return result;
  }
  const Mat3 r = rotation_from_cross_covariance(m);
  result.target_from_source = Pose(r, target_mean - r * source_mean);  // eq. 15
  result.status = Status::ok;
  return result;
}

}  // namespace artrack
