#include "artrack/core/reprojection.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "artrack/core/option_checks.hpp"

namespace artrack {

bool ReprojectionOptions::is_valid(std::string* why) const {
  if (!(max_iterations >= 0 && max_iterations <= 1000))
    return detail::option_fails(why, "max_iterations", "in [0, 1000]", max_iterations);
  if (!(step_tolerance >= 0 && std::isfinite(step_tolerance)))
    return detail::option_fails(why, "step_tolerance", ">= 0 and finite", step_tolerance);
  return true;
}

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

// Sum of squared reprojection errors (eq. 8), infinity when a point is not in front.
double cost(const Pose& pose, std::span<const Vec3> object, std::span<const Vec2> image) {
  double sum = 0;
  for (size_t i = 0; i < object.size(); ++i) {
    const Vec3 p = pose * object[i];
    if (!(p.z() > 0)) return std::numeric_limits<double>::infinity();
    sum += (image[i] - p.head<2>() / p.z()).squaredNorm();
  }
  return sum;
}

Pose apply_step(const Pose& pose, const Vec6& d) {
  const Vec3 w = d.head<3>();
  const double angle = w.norm();
  const Mat3 dr = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Mat3::Identity();
  return Pose(dr * pose.rotation, pose.translation + d.tail<3>());
}

}  // namespace

PoseResult reprojection_refine(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                               const Pose& initial, const ReprojectionOptions& options) {
  CheckedPoints points;
  PoseResult result;
  result.status = check_points(object, image_normalized, &points, &result.message);
  if (result.status != Status::ok) return result;
  return reprojection_refine(points, initial, options);
}

PoseResult reprojection_refine(const CheckedPoints& points, const Pose& initial,
                               const ReprojectionOptions& options) {
  const std::span<const Vec3> object = points.object;
  const std::span<const Vec2> image = points.image;
  PoseResult result;
  result.cam_from_object = initial;
  if (!options.is_valid() || !initial.is_finite()) {
    result.status = Status::invalid_input;
    result.message = "invalid reprojection options or start";
    return result;
  }
  Pose pose = initial;
  double current = cost(pose, object, image);
  if (!std::isfinite(current)) {
    result.status = Status::invalid_input;
    result.message = "the start puts a point behind the camera";
    return result;
  }
  // Levenberg-Marquardt on (dtheta, dt): the damping starts small (a start near the minimum
  // takes Gauss-Newton steps) and grows tenfold on a step that does not decrease eq. 8.
  double lambda = 1e-6;
  int steps = 0;
  for (int it = 0; it < options.max_iterations; ++it) {
    Mat6 jtj = Mat6::Zero();
    Vec6 jtr = Vec6::Zero();
    for (size_t i = 0; i < object.size(); ++i) {
      const Vec3 rx = pose.rotation * object[i];
      const Vec3 p = rx + pose.translation;
      const double iz = 1.0 / p.z();
      const Vec2 u = p.head<2>() * iz;
      Eigen::Matrix<double, 2, 3> du_dp;
      du_dp << iz, 0, -u.x() * iz, 0, iz, -u.y() * iz;
      Eigen::Matrix<double, 3, 6> dp;
      // p' = exp([dtheta]x) R X + t + dt: dp/dtheta = -[R X]x, dp/dt = I.
      dp.leftCols<3>() << 0, rx.z(), -rx.y(), -rx.z(), 0, rx.x(), rx.y(), -rx.x(), 0;
      dp.rightCols<3>() = Mat3::Identity();
      const Eigen::Matrix<double, 2, 6> j = du_dp * dp;
      jtj += j.transpose() * j;
      jtr += j.transpose() * (image[i] - u);
    }
    bool taken = false;
    for (int tries = 0; tries < 8 && !taken; ++tries) {
      Mat6 a = jtj;
      a.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-12);
      const Vec6 d = a.ldlt().solve(jtr);
      if (!d.allFinite()) break;
      const Pose next = apply_step(pose, d);
      const double c = cost(next, object, image);
      if (c < current) {
        const double distance = std::max(pose.translation.norm(), 1e-300);
        const bool small = d.head<3>().norm() < options.step_tolerance &&
                           d.tail<3>().norm() < options.step_tolerance * distance;
        pose = next;
        current = c;
        lambda = std::max(lambda * 0.1, 1e-12);
        taken = true;
        ++steps;
        if (small) it = options.max_iterations;
      } else {
        lambda *= 10;
      }
    }
    if (!taken) break;  // no step decreases eq. 8: at its minimum to rounding
  }
  result.cam_from_object = pose;
  result.status = Status::ok;
  result.iterations = steps;
  result.objective = current;
  result.points_used = static_cast<int>(object.size());
  finish_result(result, object, image);
  return result;
}

}  // namespace artrack
