#include "artrack/core/absolute_orientation.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>

#include "artrack/core/pose_result.hpp"

namespace artrack {

namespace {

Mat3 rotation_by_svd(const Mat3& m) {
  Eigen::JacobiSVD<Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 u = svd.matrixU();
  const Mat3& v = svd.matrixV();
  if (u.determinant() * v.determinant() < 0) u.col(2) = -u.col(2);
  return u * v.transpose();
}

}  // namespace

Mat3 rotation_from_cross_covariance(const Mat3& cross_covariance) {
  // M = U S V^T; R = U V^T maximizes tr(R^T M) (Lu, Hager & Mjolsness 2000 write U^t M V = S,
  // R = V U^t with its M^T; the same thing). If det(M) < 0 the best proper rotation flips the singular
  // vector of the smallest singular value.
  //
  // This runs once per OI iteration, so instead of an iterative SVD: the closed-form
  // eigen-decomposition of M^T M = V S^2 V^T gives v1, v2 (two largest); u1 = M v1 / |M v1|,
  // u2 = the part of M v2 orthogonal to u1; u3 = u1 x u2 and v3 = v1 x v2 complete both
  // frames as proper rotations, which is exactly the reflection-corrected optimum. It needs
  // only the two largest singular values to be clear of zero (true for any non-collinear
  // object, coplanar ones included); otherwise, or if the result is not a rotation to 1e-10,
  // the Jacobi SVD decides.
  const Mat3& m = cross_covariance;
  Eigen::SelfAdjointEigenSolver<Mat3> eigen;
  eigen.computeDirect(m.transpose() * m);
  const Vec3 ev = eigen.eigenvalues();  // ascending
  if (ev(2) > 0 && ev(1) > 1e-14 * ev(2)) {
    const Vec3 v1 = eigen.eigenvectors().col(2), v2 = eigen.eigenvectors().col(1);
    const Vec3 u1 = (m * v1).normalized();
    const Vec3 mv2 = m * v2;
    const Vec3 u2 = (mv2 - u1.dot(mv2) * u1).normalized();
    const Mat3 r =
        u1 * v1.transpose() + u2 * v2.transpose() + u1.cross(u2) * v1.cross(v2).transpose();
    if (r.allFinite() && (r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-10)
      return r;
  }
  return rotation_by_svd(m);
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

Vec3 translation_from_projections(const Mat3& cam_from_object_rotation,
                                  std::span<const Vec3> object,
                                  std::span<const Vec2> image_normalized) {
  Mat3 ata = Mat3::Zero();
  Vec3 atb = Vec3::Zero();
  for (size_t i = 0; i < object.size(); ++i) {
    const Vec3 q = cam_from_object_rotation * object[i];
    const double u = image_normalized[i].x(), v = image_normalized[i].y();
    const Vec3 a1(1, 0, -u), a2(0, 1, -v);
    ata += a1 * a1.transpose() + a2 * a2.transpose();
    atb += a1 * (u * q.z() - q.x()) + a2 * (v * q.z() - q.y());
  }
  return ata.ldlt().solve(atb);
}

}  // namespace artrack
