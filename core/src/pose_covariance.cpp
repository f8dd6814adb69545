#include "artrack/core/pose_covariance.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace artrack {

namespace {

// sigma^2 (sum_i J_i^T J_i)^-1 with J_i = D_i d(x/z, y/z)/d(dtheta, dt), D_i = image_jacobian(
// the point's normalized position): the identity for normalized units, the camera's pixel
// Jacobian for pixels.
template <typename ImageJacobian>
std::optional<Mat6> covariance(const Pose& cam_from_object, std::span<const Vec3> object,
                               double sigma, ImageJacobian image_jacobian) {
  if (object.size() < 3 || !(sigma > 0) || !std::isfinite(sigma)) return std::nullopt;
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
    j = image_jacobian(Vec2(p.head<2>() / p.z())) * j;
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
  const Mat6 c = ldlt.solve(Mat6::Identity()) * (sigma * sigma);
  if (!c.allFinite()) return std::nullopt;
  return Mat6(0.5 * (c + c.transpose()));
}

}  // namespace

std::optional<Mat6> pose_covariance(const Pose& cam_from_object, std::span<const Vec3> object,
                                    double sigma_normalized) {
  return covariance(cam_from_object, object, sigma_normalized,
                    [](const Vec2&) { return Eigen::Matrix2d::Identity(); });
}

std::optional<Mat6> pose_covariance(const Pose& cam_from_object, const std::vector<Vec3>& object,
                                    double sigma_normalized) {
  return pose_covariance(cam_from_object, std::span<const Vec3>(object), sigma_normalized);
}

std::optional<Mat6> pose_covariance_px(const Camera& camera, const Pose& cam_from_object,
                                       std::span<const Vec3> object, double sigma_px) {
  return covariance(cam_from_object, object, sigma_px,
                    [&camera](const Vec2& x) { return camera.pixel_jacobian(x); });
}

double noise_from_residual(double residual_rms, size_t points) {
  const double n = static_cast<double>(points);
  if (!(2 * n > 6) || !std::isfinite(residual_rms)) return kNaN;
  return std::sqrt(n * residual_rms * residual_rms / (2 * n - 6));
}

}  // namespace artrack
