// The one result shape shared by every solver, for points and for lines (POSIT, NPL, OI, the
// planar solver, NLL, and the solve() dispatcher over them), and the input checks they share,
// done once per problem.
#pragma once

#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "artrack/core/pose.hpp"
#include "artrack/core/pose_covariance.hpp"
#include "artrack/core/types.hpp"

namespace artrack {

// The pose methods, by the names `artrack solve` takes: "posit", "posit+oi", "npl", "npl+oi",
// "oi", "planar", "planar+oi", "nll", "nll+oi", "auto".
enum class Method { posit, posit_oi, npl, npl_oi, oi, planar, planar_oi, nll, nll_oi, automatic };
std::optional<Method> method_from_string(std::string_view name);
std::string_view to_string(Method method);

struct PoseResult {
  Status status = Status::invalid_input;
  Method method = Method::automatic;  // the method that produced it (solve(): what auto chose)
  Pose cam_from_object;
  int iterations = 0;          // iterations of the method (0 for closed-form steps)
  double objective = kNaN;     // the method's own objective at exit (OI: eq. 19 / eq. 46)
  double residual_rms = kNaN;  // image-space RMS, normalized units (multiply by f for pixels)
  // POS deformation G / s^2 (DeMenthon & Davis 1995 sec. 12), dimensionless.
  double deformation = kNaN;
  int points_used = 0;         // points the linear step used (NPL subsets for large n)
  // NPL: sensitivity bound on |x_e| / |x| (Ansar & Daniilidis 2003 sec. 3).
  double predicted_error = kNaN;
  const char* message = "";    // why a status is not ok, or a note on an ok result
  // The pose's first-order covariance (pose_covariance.hpp: over (dtheta, dt), the rotation
  // error as small angles about the camera's axes in radians, then the translation's error in
  // object units). solve() fills it for ok results (SolveOptions::covariance says at which
  // noise); NaN from the single solvers, for line problems, and where the points do not
  // determine it.
  Mat6 covariance = Mat6::Constant(kNaN);
  double covariance_noise = kNaN;  // the per-coordinate image noise it assumed (its units)
  // Other minima that explain the image nearly as well, best first, ok ones only: for planar
  // targets the second solution of the two-fold ambiguity (a tracker chooses by continuity).
  std::vector<PoseResult> alternatives;

  bool ok() const { return status == Status::ok; }
  const PoseResult* alternative() const {
    return alternatives.empty() ? nullptr : &alternatives.front();
  }
};

// Shape of an object point set, from the singular values of its centred coordinates.
enum class PointGeometry { general, coplanar, collinear, coincident };

struct GeometryInfo {
  PointGeometry geometry = PointGeometry::coincident;
  Vec3 centroid = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();  // plane normal (smallest singular vector), meaningful if coplanar
  double planarity = 0.0;       // sigma_min / sigma_max of the centred points
};

// Relative singular-value thresholds below which points count as coplanar / collinear. The
// threshold is relative to the spread of the points so it does not depend on units.
inline constexpr double kCoplanarTolerance = 1e-6;
inline constexpr double kCollinearTolerance = 1e-6;

GeometryInfo classify_points(std::span<const Vec3> object);

// Common validation: sizes match, n >= min_points, all coordinates finite, object points neither
// coincident nor collinear. Returns ok or the failing status with a message.
Status check_correspondences(std::span<const Vec3> object, std::span<const Vec2> image,
                             int min_points, const char** message);

// Point correspondences that passed check_correspondences (for at least 4 points), with their
// geometry. The solvers' overloads that take one do not check again: solve() checks a problem
// once, whichever solvers it then runs.
struct CheckedPoints {
  std::span<const Vec3> object;
  std::span<const Vec2> image;  // normalized
  GeometryInfo geometry;
};
// ok and *checked filled, or the failing status and its message (as check_correspondences).
Status check_points(std::span<const Vec3> object, std::span<const Vec2> image,
                    CheckedPoints* checked, const char** message);

// A pose whose image residual exceeds this fraction of the image points' own RMS spread explains
// nothing: no plausible noise does that (right answers stay far below it at a pixel of noise,
// a solver's landing in a wrong minimum far above it).
inline constexpr double kImplausibleResidualShare = 0.2;
bool implausible_residual(double residual_rms, std::span<const Vec2> image_normalized);

// Fills residual_rms and turns an ok result whose pose puts a point at z <= 0, or whose residual
// is implausible, into not_converged (a solver that "lands wrong" must say so).
void finish_result(PoseResult& result, std::span<const Vec3> object,
                   std::span<const Vec2> image_normalized);

}  // namespace artrack
