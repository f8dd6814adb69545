// How well one frame's points pin down a pose: the first-order covariance of the pose that
// minimizes image-space error, when every image coordinate carries independent noise of
// standard deviation sigma.
//
// The perturbation is the one the pose filter (track/pose_filter.hpp) uses: a small rotation
// dtheta about the camera's axes and a translation dt in camera coordinates,
//   R' = exp([dtheta]x) R,  t' = t + dt,
// so that a camera point p = R X + t moves by dtheta x (R X) + dt. The order is (dtheta_x,
// dtheta_y, dtheta_z, dt_x, dt_y, dt_z): radians, then the object points' units (metres for a
// scene in metres). dt is the error of t itself; dtheta is the rotation error R' R^T as a
// small-angle (Rodrigues) vector in the camera frame. With J_i the 2x6 Jacobian of point i's
// image position with respect to (dtheta, dt), the Gauss-Newton covariance is
// sigma^2 (sum_i J_i^T J_i)^-1: the covariance of a maximum-likelihood estimate propagated
// backwards through the measurement function (Hartley & Zisserman, Multiple View Geometry,
// 2nd ed., sec. 5.2.3, result 5.10), Cramer-Rao for Gaussian noise. Ansar & Daniilidis 2003 sec. 3
// bounds the error of NPL's linear solution at a given noise (a scalar, npl_sensitivity.hpp); a
// filter weighing one frame against the next, or a user fusing poses, needs the full 6x6 shape (a
// tag seen head-on fixes its rotation about the optical axis far better than its tilt), which this
// gives.
//
// Two image units. In normalized coordinates (x/z, y/z) J_i is the projection's Jacobian and
// sigma is in normalized units. In pixels (pose_covariance_px) J_i goes on through the camera
// (fx, fy and the distortion's Jacobian at the point), so that noise isotropic in pixels, as a
// detector's corner noise is, is weighed right where fx != fy or the lens distorts; sigma is in
// pixels. Either way the covariance is in radians and object units.
//
// sigma itself: known (a stated noise), or estimated from the fit's residual as the sum of
// squared residuals over its 2N - 6 degrees of freedom (H&Z sec. 5.1.3 / A6.8: the residual of
// a least-squares fit of d parameters to n measurements has expectation (n - d) sigma^2).
// Validated by Monte Carlo against the solver (tests/core/pose_covariance_test.cpp, FINDINGS).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"

namespace artrack {

using Mat6 = Eigen::Matrix<double, 6, 6>;

// Nullopt when the points do not determine the pose to first order (fewer than 3 points, all
// behind the camera, or an information matrix that is numerically singular), or sigma <= 0.
std::optional<Mat6> pose_covariance(const Pose& cam_from_object, const std::vector<Vec3>& object,
                                    double sigma_normalized);
std::optional<Mat6> pose_covariance(const Pose& cam_from_object, std::span<const Vec3> object,
                                    double sigma_normalized);
// The same for noise of sigma_px pixels per coordinate, the Jacobian taken through `camera`.
std::optional<Mat6> pose_covariance_px(const Camera& camera, const Pose& cam_from_object,
                                       std::span<const Vec3> object, double sigma_px);

// The per-coordinate noise a fit's residual shows: sqrt(SSR / (2N - 6)), where residual_rms is
// the RMS image distance over the N points (reprojection_rms_*: SSR = N rms^2). NaN when
// 2N <= 6 (an exact fit: no degrees of freedom left) or the residual is not finite.
double noise_from_residual(double residual_rms, size_t points);

// Poses fitted to edges (a corner_object tracked by its outline: track/object_tracker.hpp). The
// measurements are image points found along each model edge, and what the fit sees of each is
// its signed distance to the projected model edge's line (the along-edge position is not
// measured). In normalized coordinates, with l = P_a x P_b the line through the camera points of
// the segment's ends (the normal of its interpretation plane) and u = (x, y, 1) an edge point,
//   d = l . u / |(l_1, l_2)|,
// and J_i is the 1x6 Jacobian of d with respect to the same (dtheta, dt) as above (left
// perturbation: P -> P + dtheta x (R X) + dt). The covariance is again sigma^2 (sum_i J_i^T
// J_i)^-1, H&Z result 5.10 with one scalar measurement per point (the point-to-line error of
// model-based edge tracking: Drummond & Cipolla 2002, Comport et al. 2006; its covariance as
// in H&Z). sigma is the noise of one distance (normalized units): a point's image noise
// across the edge.
using Segment3 = std::pair<Vec3, Vec3>;
// segments[k]'s edge points, points[k] (normalized coordinates). Nullopt with fewer than 6
// points in front of the camera, a segment whose line is undefined at the pose being skipped,
// an information matrix numerically singular (edges all parallel, or of one plane seen
// edge-on), or sigma <= 0.
std::optional<Mat6> edge_pose_covariance(const Pose& cam_from_object,
                                         std::span<const Segment3> segments,
                                         const std::vector<std::vector<Vec2>>& points,
                                         double sigma_normalized);
// The noise a fit to edges shows: sqrt(SSR / (N - 6)) over the N edge points' distances (as
// noise_from_residual, with one coordinate per point). NaN when N <= 6 or nothing finite.
double edge_noise_from_residual(const Pose& cam_from_object, std::span<const Segment3> segments,
                                const std::vector<std::vector<Vec2>>& points);

}  // namespace artrack
