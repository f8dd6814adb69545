// Planar pose with both minima of the two-fold ambiguity, for coplanar points (a tag's corners,
// a chessboard).
//
// Method: the homography between the object plane and the normalized image, and the two
// rotations that agree with its Jacobian at the target's centre (Collins & Bartoli's
// infinitesimal plane-based pose, IPPE, PAMI 2014): the local perspective ambiguity there is
// exactly the two-fold planar ambiguity. The translation of each rotation is then the linear
// least-squares solution of the projection equations. Both solutions are returned best first by
// image residual, so that a tracker can choose by continuity. By default each minimum then
// ends at the image reprojection error's minimum of its basin (refine_reprojection: a few
// Levenberg-Marquardt steps, reprojection.hpp), the maximum-likelihood pose for noise in the
// image: on ViSP's rendered tags from ViSP's own corners the closed form was up to 1.10x
// OpenCV's ITERATIVE by (err + 0.05) / (ITERATIVE's + 0.05), OI 1.02x, with the step 1.000 on
// every tag; on seeded synthetic problems it lowered the mean rotation error with noise in the
// image and in object space alike (BENCHMARKS.md, "The planar solver against OpenCV's
// ITERATIVE").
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
#include "artrack/core/reprojection.hpp"

namespace artrack {

struct PlanarOptions {
  // Refine each solution with OI (Lu, Hager & Mjolsness 2000) inside the minimum it belongs to.
  bool refine_with_oi = false;
  OiOptions oi;
  // End each minimum (after OI, when asked) with a few Levenberg-Marquardt steps on the image
  // reprojection error (reprojection.hpp; Lu, Hager & Mjolsness 2000 sec. 2.2, eq. 8): where
  // the points' noise is in the image (a detector's corners) that is the maximum-likelihood
  // pose, which neither the closed form nor OI's object-space objective reaches. Off: the
  // closed form (IPPE) itself, or OI's minimum.
  bool refine_reprojection = true;
  ReprojectionOptions reprojection;
  // The OI options' check (the only fields with a range).
  bool is_valid(std::string* why = nullptr) const {
    return oi.is_valid(why) && reprojection.is_valid(why);
  }
};

// The better of the two minima by image residual, the other in `alternatives` when it is ok
// too. Status not_converged (with the better pose) when neither passes finish_result's checks.
// method: planar, or planar_oi with refine_with_oi (with the reprojection step both end at the
// same minima; OI then only costs time).
PoseResult planar_pose(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                       const PlanarOptions& options = {});
// The same on points already checked (check_points): no second check.
PoseResult planar_pose(const CheckedPoints& points, const PlanarOptions& options = {});

}  // namespace artrack
