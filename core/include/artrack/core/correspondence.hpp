// Correspondence search for unlabeled image points by the minimum POS deformation measure
// (paper 002 sec. 12 and 17), confirmed by the POSIT + OI residual.
//
// Given n model points and m >= n image points (extra, spurious points allowed), find which
// image point each model point is. Without a prior: four model points spanning the largest
// tetrahedron form a basis; every ordered choice of four image points for it is solved by
// POSIT on those four (A is then square, POS exact): a wrong choice deforms the object and
// shows a large G. Each surviving basis predicts where the other model points project; they
// take the nearest free image points; the full assignments are ranked by G over all n points,
// and the best few are confirmed by the image residual of POSIT refined by OI. With a prior
// pose (the previous frame, sec. 17), each model point only considers image points within a
// gate around its predicted position, which keeps the search small.
#pragma once

#include <array>
#include <limits>
#include <span>
#include <vector>

#include "artrack/core/oi.hpp"
#include "artrack/core/pose_result.hpp"

namespace artrack {

// POSIT on exactly four non-coplanar points (the first is the reference): A is square, so POS
// is exact and its deformation G (sec. 12) alone says how far the four image points are from
// any view of the four object points. A is inverted once; each solve is a few microseconds.
// Used by the correspondence search below and by the tracker's acquisition.
class BasisPosit {
 public:
  explicit BasisPosit(const std::array<Vec3, 4>& object);
  bool valid() const { return valid_; }  // false for coplanar points
  // G of the four image points (normalized), and the pose; infinity where POS fails.
  // give_up_above: return after the first (scaled orthographic) iteration when its G exceeds
  // this, without the pose (perspective corrections move G little next to a wrong basis's).
  double solve(const std::array<Vec2, 4>& image_normalized, Pose* pose,
               double give_up_above = std::numeric_limits<double>::infinity()) const;

 private:
  Mat3 b_inverse_;
  Vec3 m0_;
  std::array<Vec3, 3> vectors_;
  bool valid_ = false;
};

struct MatchOptions {
  // Prior pose (cam_from_object) and gate radius, normalized image units, for tracking.
  const Pose* prior = nullptr;
  double gate = 0.05;
  // Bases whose four-point deformation G exceeds this are dropped (wrong correspondences give
  // G of order 1; right ones near 0 up to noise).
  double max_basis_deformation = 0.3;
  // Full assignments confirmed by POSIT + OI (lowest G first).
  int confirm = 5;
  // The search gives up (status not_converged) beyond this many bases.
  long max_bases = 2'000'000;
  OiOptions oi;
  bool is_valid() const { return gate > 0 && confirm >= 1 && max_basis_deformation > 0; }
};

struct MatchResult {
  PoseResult pose;              // status, pose, residual of the chosen assignment
  std::vector<int> assignment;  // image index for each model point
  double deformation = kNaN;    // POS deformation G of the chosen assignment (all n points)
  long bases_tried = 0;         // four-point bases examined
  long assignments_scored = 0;  // full assignments ranked by G
};

// The search grows with n m^4 (bases of four image points): larger problems are refused
// (invalid_input) rather than left to run for minutes (1000 points did).
inline constexpr int kMaxMatchModelPoints = 64;
inline constexpr int kMaxMatchImagePoints = 256;

MatchResult match_points(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                         const MatchOptions& options = {});

}  // namespace artrack
