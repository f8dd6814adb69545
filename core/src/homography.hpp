// The least-squares homography shared by the planar pose (planar.cpp) and the coplanar
// correspondence search (planar_correspondence.cpp).
#pragma once

#include <Eigen/Cholesky>
#include <span>

#include "artrack/core/types.hpp"

namespace artrack::detail {

// Homography with h22 = 1 mapping plane points (x, y) to normalized image points, by linear
// least squares over 2n equations (exact for n = 4). Plane points are centred and scaled to
// unit RMS by the caller, which keeps the 8x8 normal equations well conditioned. False where
// the normal equations have no finite solution.
inline bool least_squares_homography(std::span<const Vec2> plane, std::span<const Vec2> image,
                                     Mat3* h) {
  Eigen::Matrix<double, 8, 8> ata = Eigen::Matrix<double, 8, 8>::Zero();
  Eigen::Matrix<double, 8, 1> atb = Eigen::Matrix<double, 8, 1>::Zero();
  for (size_t i = 0; i < plane.size(); ++i) {
    const double x = plane[i].x(), y = plane[i].y(), u = image[i].x(), v = image[i].y();
    Eigen::Matrix<double, 8, 1> r1, r2;
    r1 << x, y, 1, 0, 0, 0, -u * x, -u * y;
    r2 << 0, 0, 0, x, y, 1, -v * x, -v * y;
    ata.selfadjointView<Eigen::Lower>().rankUpdate(r1);
    ata.selfadjointView<Eigen::Lower>().rankUpdate(r2);
    atb += r1 * u + r2 * v;
  }
  const Eigen::LDLT<Eigen::Matrix<double, 8, 8>> ldlt(ata.selfadjointView<Eigen::Lower>());
  const Eigen::Matrix<double, 8, 1> sol = ldlt.solve(atb);
  if (ldlt.info() != Eigen::Success || !sol.allFinite()) return false;
  *h << sol(0), sol(1), sol(2), sol(3), sol(4), sol(5), sol(6), sol(7), 1.0;
  return true;
}

}  // namespace artrack::detail
