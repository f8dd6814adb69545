#include "artrack/core/pose_covariance.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace artrack {

namespace {

// sigma^2 (J^T J)^-1 from the information matrix J^T J, symmetrized; none where J^T J is not
// positive definite or badly conditioned: a near-zero pivot relative to the largest means a
// direction the measurements do not constrain (collinear points, parallel edges), whose variance
// would be meaningless.
std::optional<Mat6> covariance_from_information(const Mat6& information, double sigma) {
  const Eigen::LDLT<Mat6> ldlt(information);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return std::nullopt;
  const auto d = ldlt.vectorD();
  if (!(d.minCoeff() > 1e-12 * d.maxCoeff())) return std::nullopt;
  const Mat6 c = ldlt.solve(Mat6::Identity()) * (sigma * sigma);
  if (!c.allFinite()) return std::nullopt;
  return Mat6(0.5 * (c + c.transpose()));
}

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
  return covariance_from_information(information, sigma);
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

namespace {

// The line of a segment at a pose (homogeneous, normalized coordinates), scaled so that l . u
// is the signed distance of u = (x, y, 1); false where undefined (behind the camera, or the
// segment through the centre).
bool segment_line(const Pose& pose, const Segment3& s, Vec3* pa, Vec3* pb, Vec3* line,
                  double* scale) {
  *pa = pose * s.first;
  *pb = pose * s.second;
  if (!(pa->z() > 1e-12) || !(pb->z() > 1e-12)) return false;
  *line = pa->cross(*pb);
  const double n = line->head<2>().norm();
  if (!(n > 1e-15)) return false;
  *scale = 1 / n;
  return true;
}

}  // namespace

std::optional<Mat6> edge_pose_covariance(const Pose& cam_from_object,
                                         std::span<const Segment3> segments,
                                         const std::vector<std::vector<Vec2>>& points,
                                         double sigma_normalized) {
  const double sigma = sigma_normalized;
  if (!(sigma > 0) || !std::isfinite(sigma) || points.size() != segments.size())
    return std::nullopt;
  Mat6 information = Mat6::Zero();
  size_t used = 0;
  for (size_t k = 0; k < segments.size(); ++k) {
    Vec3 pa, pb, l;
    double scale = 0;
    if (!segment_line(cam_from_object, segments[k], &pa, &pb, &l, &scale)) continue;
    const Vec3 qa = pa - cam_from_object.translation, qb = pb - cam_from_object.translation;
    // dP = dtheta x q + dt for each end; dl = dPa x Pb + Pa x dPb.
    // dl/d(dtheta): (dtheta x qa) x Pb = -Pb x (dtheta x qa) = -[Pb]x (-[qa]x) dtheta.
    auto skew = [](const Vec3& v) {
      Mat3 m;
      m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
      return m;
    };
    Eigen::Matrix<double, 3, 6> dl;
    dl.leftCols<3>() = skew(pb) * skew(qa) - skew(pa) * skew(qb);
    dl.rightCols<3>() = -skew(pb) + skew(pa);
    for (const Vec2& x : points[k]) {
      const Vec3 u(x.x(), x.y(), 1);
      const double d = l.dot(u) * scale;
      // d = (l . u) / |l_12|: dd = (u^T dl) / |l_12| - d (l_12^T dl_12) / |l_12|^2.
      Eigen::Matrix<double, 1, 6> j =
          u.transpose() * dl * scale - d * scale * scale * l.head<2>().transpose() * dl.topRows<2>();
      if (!j.allFinite()) continue;
      information += j.transpose() * j;
      ++used;
    }
  }
  if (used < 6) return std::nullopt;
  return covariance_from_information(information, sigma);
}

double edge_noise_from_residual(const Pose& cam_from_object, std::span<const Segment3> segments,
                                const std::vector<std::vector<Vec2>>& points) {
  if (points.size() != segments.size()) return kNaN;
  double ss = 0;
  size_t n = 0;
  for (size_t k = 0; k < segments.size(); ++k) {
    Vec3 pa, pb, l;
    double scale = 0;
    if (!segment_line(cam_from_object, segments[k], &pa, &pb, &l, &scale)) continue;
    for (const Vec2& x : points[k]) {
      const double d = l.dot(Vec3(x.x(), x.y(), 1)) * scale;
      if (!std::isfinite(d)) continue;
      ss += d * d;
      ++n;
    }
  }
  if (n <= 6) return kNaN;
  return std::sqrt(ss / static_cast<double>(n - 6));
}

}  // namespace artrack
