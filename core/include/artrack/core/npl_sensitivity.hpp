// Error prediction for NPL: the sensitivity analysis of Ansar & Daniilidis 2003, sec. 3.2.
//
// The linear system M x = 0 of eq. 8 holds for the true x~ with the true M~ = M + M_e. The
// error x_e = x~ - x splits into x_n, normal to Ker(M), bounded by eq. 16:
//   |x_n| <= lambda |M^+|_F |M_e|_F |x|,   1 <= lambda <= 2,
// and x_p in Ker(M), which the linear system cannot see: eqs. 17-21 bound it from the
// quadratic relations x_ii x_jj = x_ij^2 that the true solution satisfies (first order), taking
// for each point the smallest bound over the triples (i, j, k). The total bound is
// |x_n| + |x_p|. x = (x_12, ..., x_(n-1)n, x_11, ..., x_nn, rho) with x_ij = t_i t_j.
#pragma once

#include <span>

#include "artrack/core/types.hpp"

namespace artrack {

struct NplErrorBound {
  double normal = kNaN;  // bound on |x_n| (eq. 16)
  double kernel = kNaN;  // bound on |x_p| (eqs. 17-21)
  double total = kNaN;   // |x_n| + |x_p|
  double solution_norm = kNaN;  // |x|
};

// The x of depth scalings t_i (camera point = t_i (x_i, y_i, 1)): x_ij = t_i t_j, rho = 1.
Eigen::VectorXd npl_solution_vector(std::span<const double> depths);

// The experiment of sec. 4.3: M_e known exactly from the true image points. Two readings of
// "calculate x_n using this":
//   vector:    x_n = -lambda M^+ M_e x itself, and eq. 19 with its actual components;
//   frobenius: eq. 16's bound |x_n| <= lambda |M^+|_F |M_e|_F |x|, every component of x_n
//              bounded by it in eq. 19 (the bound the section derives);
//   vector_norm: |x_n| = lambda |M^+ M_e x| exactly, bounding every component in eq. 19.
// On the sec. 4.3 experiment (tests/core/npl_sensitivity_test.cpp prints the shares): `vector`
// underestimates most errors, `frobenius` none but far above them, `vector_norm` about as few
// as the paper reports.
// Points with depth 0 make the bound NaN.
enum class NormalPart { vector, frobenius, vector_norm };
NplErrorBound npl_error_bound_exact(std::span<const Vec3> object,
                                    std::span<const Vec2> image_normalized,
                                    std::span<const double> depths,
                                    std::span<const Vec2> image_true, double lambda,
                                    NormalPart normal = NormalPart::vector);

// The per-solve prediction from an assumed image noise sigma (normalized units, both
// coordinates of every point): M_e x is linear in the noise, so the components of
// x_n = -M^+ M_e x have first-order deviations sigma |row of M^+ J|; lambda times those enter
// eq. 16 and eq. 19 (by the triangle inequality).
NplErrorBound npl_error_bound(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                              std::span<const double> depths, double sigma, double lambda);

}  // namespace artrack
