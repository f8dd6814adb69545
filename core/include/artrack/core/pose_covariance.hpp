// How well one frame's points pin down a pose: the first-order covariance of the pose that
// minimizes image-space error, when every image coordinate carries independent noise of
// standard deviation sigma (normalized image units: pixels / f).
//
// The perturbation is the one the pose filter (track/pose_filter.hpp) uses: a small rotation
// dtheta about the camera's axes and a translation dt in camera coordinates,
//   R' = exp([dtheta]x) R,  t' = t + dt,
// so that a camera point p = R X + t moves by dtheta x (R X) + dt. With J_i the 2x6 Jacobian
// of point i's projection (x/z, y/z) with respect to (dtheta, dt), the Gauss-Newton covariance
// is sigma^2 (sum_i J_i^T J_i)^-1 (Cramer-Rao for Gaussian noise). Paper 000 sec. 3 bounds the
// error of NPL's linear solution at a given noise (a scalar, npl_sensitivity.hpp); a filter
// weighing one frame against the next needs the full 6x6 shape (a tag seen head-on fixes its
// rotation about the optical axis far better than its tilt), which this gives.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "artrack/core/pose.hpp"

namespace artrack {

using Mat6 = Eigen::Matrix<double, 6, 6>;

// Nullopt when the points do not determine the pose to first order (fewer than 3 points, all
// behind the camera, or an information matrix that is numerically singular).
std::optional<Mat6> pose_covariance(const Pose& cam_from_object, const std::vector<Vec3>& object,
                                    double sigma_normalized);

}  // namespace artrack
