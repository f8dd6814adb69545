// Orthogonal Iteration: Lu, Hager & Mjolsness, "Fast and Globally Convergent Pose Estimation
// from Video Images" (PAMI 2000; docs/DESIGN.md lists the papers).
//
// Minimizes the object-space collinearity error E(R, t) = sum |(I - V_i)(R p_i + t)|^2
// (eq. 19) with V_i = v_i v_i^T / v_i^T v_i (eq. 18): each iteration solves the absolute
// orientation problem (25)-(26) between p_i and V_i q_i^(k), then t = t(R) from (20).
// Globally convergent: E never increases (eq. 32).
//
// Depth weighting (sec. 3.5, eq. 46): the object-space error of a point grows with its depth,
// so the unweighted objective leans towards far points. Weights 1 / d_i^2, re-estimated from
// the current depths at every iteration, turn the object-space error into (approximately) the
// image-space error, i.e. the maximum-likelihood objective under isotropic pixel noise.
//
// Preconditions: >= 3 non-collinear points (>= 4 for a unique pose), normalized image points.
#pragma once

#include <string>

#include <span>

#include "artrack/core/pose_result.hpp"

namespace artrack {

enum class OiWeighting {
  none,   // eq. 19: the globally convergent object-space objective
  depth,  // eq. 46: weights 1/d_i^2 re-estimated as the depths change
};

struct OiOptions {
  int max_iterations = 100;
  // Stop when the decrease of the objective still to come is below this fraction of it. OI
  // converges linearly (successive decreases shrink by a ratio rho), so what remains is
  // estimated as d rho / (1 - rho) from the last decrease d: slowly converging problems
  // (planar targets, rho near 1) are not stopped early. 1e-3: tighter tolerances cost
  // iterations without changing the mean pose errors (BENCHMARKS.md).
  double relative_tolerance = 1e-3;
  // ... or falls below this absolute value (noise-free data converge towards E = 0). The
  // weighted objective is in squared normalized image units, the unweighted one in squared
  // object units: both are far above this for any real measurement.
  double absolute_tolerance = 1e-24;
  OiWeighting weighting = OiWeighting::depth;
  // Planar targets (coplanar object points): where the objective decreases slowly (successive
  // decreases shrinking by less than half), extrapolate the last rotation increment and keep
  // the lowest objective found (E never increases, eq. 32); stop only when the rotation still
  // to come is small too, the decrease taken under one set of weights. From a start inside
  // the valley between the two minima of the planar ambiguity, plain OI crawls along it for
  // hundreds of iterations, and its objective rule stopped it degrees short. false: plain OI
  // (Lu, Hager & Mjolsness 2000 as written). Not used on general points (oi.cpp says why).
  bool accelerate = true;
  // Another minimum's rotation (planar_pose refines each of its two minima inside its own
  // basin): an extrapolation that would bring the rotation nearer to it than to the start is
  // not taken.
  const Mat3* rival_rotation = nullptr;
  // Record E after every iteration (unweighted objective, eq. 19) into `history`, for tests.
  double* history = nullptr;
  int history_capacity = 0;
  // False, and the field and its allowed range in *why, for options out of range.
  bool is_valid(std::string* why = nullptr) const;
};

// OI from its own weak-perspective start (sec. 3.4).
PoseResult oi(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
              const OiOptions& options = {});
// OI from a given pose (POSIT, NPL, planar, the previous frame).
PoseResult oi_refine(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                     const Pose& initial_cam_from_object, const OiOptions& options = {});
// The same on points already checked (check_points): no second check.
PoseResult oi(const CheckedPoints& points, const OiOptions& options = {});
PoseResult oi_refine(const CheckedPoints& points, const Pose& initial_cam_from_object,
                     const OiOptions& options = {});

// OI for general constraints: point i must lie in the range of the orthogonal projector
// projectors[i] (V_i of eq. 18 for a point's line of sight; I - n n^T for a point of a 3D line
// that must lie in its image line's interpretation plane, as NLL's refinement uses it). The
// objective, the iteration and its convergence proof (eqs. 19-33) only use that V_i is an
// orthogonal projector. residual_rms is not filled (no image points).
PoseResult oi_refine_projectors(std::span<const Vec3> object, std::span<const Mat3> projectors,
                                const Pose& initial_cam_from_object, const OiOptions& options = {});

// The optimal translation for a rotation, t(R) of eq. 20 (unweighted).
Vec3 oi_translation(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                    const Mat3& cam_from_object_rotation);

// The weak-perspective initial rotation of sec. 3.4 with t from eq. 41.
Pose oi_weak_perspective_start(std::span<const Vec3> object,
                               std::span<const Vec2> image_normalized);

}  // namespace artrack
