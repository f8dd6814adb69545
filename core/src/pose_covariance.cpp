#include "artrack/core/pose_covariance.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace artrack {

std::optional<Mat6> pose_covariance(const Pose& cam_from_object, const std::vector<Vec3>& object,
                                    double sigma_normalized) {
  if (object.size() < 3 || !(sigma_normalized > 0) || !std::isfinite(sigma_normalized))
    return std::nullopt;
  Mat6 information = Mat6::Zero();
  int used = 0;
  for (const Vec3& x : object) {
    const Vec3 q = cam_from_object.rotation * x;  // the rotated point, about the camera centre
    const Vec3 p = q + cam_from_object.translation;
    if (!(p.z() > 1e-12)) continue;
    // d(x/z, y/z)/dp, then dp/d(dtheta) = -[q]x and dp/dt = I.
    Eigen::Matrix<double, 2, 3> projection;
    projection << 1 / p.z(), 0, -p.x() / (p.z() * p.z()), 0, 1 / p.z(), -p.y() / (p.z() * p.z());
    Mat3 cross;
    cross << 0, -q.z(), q.y(), q.z(), 0, -q.x(), -q.y(), q.x(), 0;
    Eigen::Matrix<double, 2, 6> j;
    j.leftCols<3>() = -projection * cross;
    j.rightCols<3>() = projection;
    information += j.transpose() * j;
    ++used;
  }
  if (used < 3) return std::nullopt;
  const Eigen::LDLT<Mat6> ldlt(information);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return std::nullopt;
  // Conditioning: a near-zero pivot relative to the largest means a direction the points do
  // not constrain (collinear points); its variance would be meaningless.
  const auto d = ldlt.vectorD();
  if (!(d.minCoeff() > 1e-12 * d.maxCoeff())) return std::nullopt;
  const Mat6 covariance = ldlt.solve(Mat6::Identity()) * (sigma_normalized * sigma_normalized);
  if (!covariance.allFinite()) return std::nullopt;
  return Mat6(0.5 * (covariance + covariance.transpose()));
}

}  // namespace artrack
