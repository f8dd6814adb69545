// Correspondence search for unlabeled image points by the minimum POS deformation measure
// (DeMenthon & Davis 1995 sec. 12 and 17), confirmed by the POSIT + OI residual.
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
//
// Coplanar model points (a flat dot target) have no POSIT basis: four of them are related to
// their images by a homography, which always exists, so a wrong choice of four image points
// shows itself not in the fit but in the homography's columns: h1 and h2 are the images of the
// plane's two axes, lambda r1 and lambda r2, and sec. 12's measure G = |I.J| + |I.I - J.J| applies
// to them as it does to POS's I and J (BasisPlanar). The planar pose (planar.hpp, both minima of
// the two-fold ambiguity) takes POSIT's place in the confirmation. Without a prior, the four
// image points of a basis are drawn from each image point's nearest neighbours, the model's
// basis being a point and its nearest model neighbours: the search then grows with m K^3 (K
// neighbours, widened in rounds) rather than m^4, which is what lets a five-dot plate be found
// among a hundred spurious spots within a frame's budget.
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

// A homography on exactly four coplanar points: the planar counterpart of BasisPosit. The map
// from the unit square to each quadrilateral is closed form (Heckbert 1989, "Fundamentals of
// texture mapping and image warping", sec. 2.2.3), so the model's side is inverted once and each
// solve is a few dozen multiplications. G is sec. 12's measure on the homography's first two
// columns, zero for any true view; infinity when the four image points cannot be a view of the
// four model points from in front of the camera (the homography puts some of them behind it).
//
// Unlike POSIT's, this G is no gate for the search: four points always fit a homography, and
// its two orthonormality conditions rest on its perspective terms, which a small or distant
// quadrilateral hardly determines (the planar pose's two-fold ambiguity: true bases of tens of
// pixels at half a pixel of noise can have a large G). A planar basis is judged by what it
// predicts for the other points instead. Which side of the plane faces the camera, though, is
// well determined (the sign of det H: the signed distance to the plane).
class BasisPlanar {
 public:
  explicit BasisPlanar(const std::array<Vec3, 4>& object);
  bool valid() const { return valid_; }  // false unless coplanar with no three collinear
  double solve(const std::array<Vec2, 4>& image_normalized, Pose* pose,
               double give_up_above = std::numeric_limits<double>::infinity()) const;
  // The homography from plane_from_object()'s plane coordinates (x, y) to the image, scaled so
  // that w > 0 at the four points; false where there is none (see above).
  bool homography(const std::array<Vec2, 4>& image_normalized, Mat3* h) const;
  // +1 when the plane frame's +z side faces the camera in the view `h`, -1 when its back does.
  static int side(const Mat3& h) { return h.determinant() < 0 ? 1 : -1; }
  const Pose& plane_from_object() const { return plane_from_object_; }

 private:
  Mat3 square_from_plane_;   // model plane coordinates -> unit square
  Pose plane_from_object_;   // object frame -> plane frame (origin at the first point, z normal)
  std::array<Vec2, 4> plane_points_;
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
  // Wall-clock budget of the search in milliseconds (0: none); the search stops when it runs
  // out and says so (MatchResult::exhausted). Checked every few hundred bases.
  double budget_ms = 0;
  // The image noise (normalized units, one coordinate's standard deviation; 0: unknown). Two
  // poses are told apart when the worse one's summed squared residual exceeds the better one's
  // by distinct_sigmas^2 noise variances (a likelihood ratio of exp(distinct_sigmas^2 / 2) for
  // Gaussian noise); with the noise unknown, by a ratio of residuals of 1.5.
  double noise = 0;
  double distinct_sigmas = 3;
  // Coplanar points seen from one side only (dots printed on a plate): the model-frame
  // direction of that side. Poses from behind are not taken. Null: either side.
  const Vec3* facing = nullptr;
  // The model's declared symmetries (symmetry.hpp: maps S of the object frame onto itself, the
  // identity among them or not): a reading whose pose is another's times some S puts every
  // model point where that one puts a point, so it is the same answer, not a rival. Readings
  // that no declared symmetry relates stay rivals. Empty: none declared.
  std::span<const Pose> symmetries;
  // False, and the field and its allowed range in *why, for options out of range.
  bool is_valid(std::string* why = nullptr) const;
};

// Another reading of the image that fits it as well as the chosen one, within the noise
// (MatchOptions::noise): a symmetric assignment, or the planar pose's second minimum.
struct MatchRival {
  std::vector<int> assignment;
  Pose cam_from_object;
  double residual_rms = kNaN;
};

struct MatchResult {
  PoseResult pose;              // status, pose, residual of the chosen assignment
  std::vector<int> assignment;  // image index for each model point
  double deformation = kNaN;    // POS deformation G of the chosen assignment (all n points)
  long bases_tried = 0;         // four-point bases examined
  long assignments_scored = 0;  // full assignments ranked by G
  // The image does not decide: other readings fit it as well (rivals, best first). With a
  // prior the chosen one is the closest to it; without one it is only the best fitting.
  bool ambiguous = false;
  std::vector<MatchRival> rivals;
  // Coplanar search without a prior: the expected number of readings as good as the chosen
  // one that chance alone would give (planar_correspondence.cpp); 1 or more is ambiguous.
  double false_alarms = kNaN;
  bool exhausted = false;  // the budget or max_bases ran out before the search was complete
  double search_ms = 0;
};

// POSIT's search grows with n m^4 (bases of four image points) and the planar one's with
// n m K^3; both stop at max_bases and at the budget, and the problem's size is bounded too:
// larger ones are refused (invalid_input).
inline constexpr int kMaxMatchModelPoints = 128;
inline constexpr int kMaxMatchImagePoints = 1024;

// Model points coplanar (classify_points) go to the planar search, others to POSIT's; with 4
// to 128 model points either way.
MatchResult match_points(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                         const MatchOptions& options = {});

}  // namespace artrack
