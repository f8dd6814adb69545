// Basic geometric types and the status values every core solver returns.
//
// Error policy of core/: solvers never throw and never print. They return a value
// whose `status` says what happened and whose `message` (a static string, never owned) says why.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products, rotations
#include <Eigen/LU>        // determinant, inverse
#include <limits>
#include <string_view>

namespace artrack {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

enum class Status {
  ok,             // a pose was found and passed the solver's own checks
  too_few,        // fewer points (or lines) than the method needs
  degenerate,     // the geometry admits no unique answer: collinear, coplanar for POSIT, ...
  not_converged,  // an iterative method hit its cap, diverged, or landed on an invalid pose
  invalid_input,  // NaN/inf coordinates, mismatched lengths, bad options
};

std::string_view to_string(Status status);

}  // namespace artrack
