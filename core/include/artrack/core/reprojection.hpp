// Refinement of a pose on the image-space reprojection error: the classical objective of
// Lu, Hager & Mjolsness 2000 sec. 2.2, eq. 8 (the sum of squared differences between the
// observed normalized image points and the projections of the object points), minimized by
// Levenberg-Marquardt from a pose already near its minimum.
//
// Why beside OI: OI minimizes the object-space collinearity error (eq. 19), or with depth
// weights (sec. 3.5, eq. 46) an approximation of the image-space error, re-weighted between
// iterations. Where a detector's corners carry the noise (in the image), eq. 8 is the
// maximum-likelihood objective for isotropic Gaussian noise, and its minimum is not OI's: on
// ViSP's rendered tags a few hundredths of a degree apart, on four corners up to 0.07 deg
// (BENCHMARKS.md, "The planar solver against OpenCV's ITERATIVE"). Lu et al. sec. 2.2 note that
// Gauss-Newton needs a start within about 15 degrees; this is used only from the planar
// solver's minima and OI's poses, which are far nearer.
//
// The step is the one pose_covariance.hpp linearizes about: R' = exp([dtheta]x) R, t' = t + dt,
// so the final normal matrix is the Gauss-Newton information that covariance inverts.
#pragma once

#include <span>
#include <string>

#include "artrack/core/pose_result.hpp"

namespace artrack {

struct ReprojectionOptions {
  // Levenberg-Marquardt iterations at most (each one a 6x6 solve). From a planar or OI pose
  // the step converges in 2-3 (measured: BENCHMARKS.md); 10 leaves room.
  int max_iterations = 10;
  // Stop when a step's rotation (radians) and its translation relative to the distance are
  // both below this.
  double step_tolerance = 1e-10;
  // False, and the field and its range in *why, for options out of range.
  bool is_valid(std::string* why = nullptr) const;
};

// The pose of least reprojection error near `initial` (eq. 8 in normalized units). The image
// residual never increases: a step that does not decrease it is not taken (the damping grows
// instead). ok with `iterations` the steps taken; invalid_input for bad options, a non-finite
// start, or a start that puts a point at z <= 0. residual_rms filled (finish_result).
PoseResult reprojection_refine(const CheckedPoints& points, const Pose& initial,
                               const ReprojectionOptions& options = {});
PoseResult reprojection_refine(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                               const Pose& initial, const ReprojectionOptions& options = {});

}  // namespace artrack
