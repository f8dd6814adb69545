// Planar pose with both minima of the two-fold ambiguity, for coplanar points (a tag's corners,
// a chessboard).
//
// Method: the homography between the object plane and the normalized image, and the two
// rotations that agree with its Jacobian at the target's centre (Collins & Bartoli's
// infinitesimal plane-based pose, IPPE, PAMI 2014): the local perspective ambiguity there is
// exactly the two-fold planar ambiguity. The translation of each rotation is then the linear
// least-squares solution of the projection equations. Both solutions are returned best first by
// image residual, so that a tracker can choose by continuity.
//
// Why not coplanar POSIT (Oberkampf, DeMenthon & Davis 1996), the extension DeMenthon & Davis 1995
// points to in sec. 8 and 18: its two branches can both settle in the wrong minimum on
// noise-free views of a tag (near fronto-parallel, off-axis), even when solved in a camera
// turned towards the target and restarted from the mirrored pose; the homography's Jacobian
// gives both minima in closed form and keeps the true one (tests/core/planar_test.cpp;
// docs/FINDINGS.md).
//
// Preconditions: >= 4 coplanar points, not all collinear, and a non-degenerate homography (at
// least 4 points in general position in the plane).
#pragma once

#include <span>

#include "artrack/core/oi.hpp"
#include "artrack/core/pose_result.hpp"

namespace artrack {

struct PlanarOptions {
  // Refine each solution with OI (Lu, Hager & Mjolsness 2000) inside the minimum it belongs to.
  bool refine_with_oi = false;
  OiOptions oi;
  // The OI options' check (the only fields with a range).
  bool is_valid(std::string* why = nullptr) const { return oi.is_valid(why); }
};

// The better of the two minima by image residual, the other in `alternatives` when it is ok
// too. Status not_converged (with the better pose) when neither passes finish_result's checks.
// method: planar, or planar_oi with refine_with_oi.
PoseResult planar_pose(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                       const PlanarOptions& options = {});
// The same on points already checked (check_points): no second check.
PoseResult planar_pose(const CheckedPoints& points, const PlanarOptions& options = {});

}  // namespace artrack
