#include "artrack/core/pose.hpp"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>

namespace artrack {

std::string_view to_string(Status status) {
  switch (status) {
    case Status::ok:
      return "ok";
    case Status::too_few:
      return "too_few";
    case Status::degenerate:
      return "degenerate";
    case Status::not_converged:
      return "not_converged";
    case Status::invalid_input:
      return "invalid_input";
  }
  return "invalid_input";
}

Mat3 nearest_rotation(const Mat3& m) {
  Eigen::JacobiSVD<Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 u = svd.matrixU();
  const Mat3& v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0) u.col(2) = -u.col(2);
  return u * v.transpose();
}

Vec3 rodrigues_from_rotation(const Mat3& rotation) {
  const Eigen::AngleAxisd aa(rotation);
  return aa.axis() * aa.angle();
}

Mat3 rotation_from_rodrigues(const Vec3& rodrigues) {
  const double angle = rodrigues.norm();
  if (angle < 1e-300) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, rodrigues / angle).toRotationMatrix();
}

}  // namespace artrack
