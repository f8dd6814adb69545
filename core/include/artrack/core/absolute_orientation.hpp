// Absolute orientation: the rigid transform that best maps one 3D point set onto another in the
// least-squares sense (Lu, Hager & Mjolsness 2000, sec. 3.1, eqs. 10-16; Arun/Horn/Umeyama SVD
// solution).
#pragma once

#include <span>

#include "artrack/core/pose.hpp"
#include "artrack/core/types.hpp"

namespace artrack {

// R* = argmax tr(R^T M) over SO(3) for a cross-covariance M = sum q'_i p'_i^T (eq. 13-16).
// The reflection case (det(V U^T) < 0, e.g. nearly coplanar noisy points) is handled by flipping
// the singular vector of the smallest singular value, which gives the best proper rotation.
Mat3 rotation_from_cross_covariance(const Mat3& cross_covariance);

struct AbsoluteOrientationResult {
  Status status = Status::invalid_input;
  Pose target_from_source;
  const char* message = "";
};

// Finds target_from_source minimizing sum w_i |target_i - (R source_i + t)|^2. Needs >= 3
// non-collinear points; weights are optional (empty = all ones) and must be >= 0.
AbsoluteOrientationResult absolute_orientation(std::span<const Vec3> source,
                                               std::span<const Vec3> target,
                                               std::span<const double> weights = {});

// The translation that best explains normalized image points for a known rotation: the linear
// least-squares solution of u_i (r3.P_i + tz) = r1.P_i + tx, v_i (r3.P_i + tz) = r2.P_i + ty.
Vec3 translation_from_projections(const Mat3& cam_from_object_rotation,
                                  std::span<const Vec3> object,
                                  std::span<const Vec2> image_normalized);

}  // namespace artrack
