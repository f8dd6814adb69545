// NLL: Ansar & Daniilidis, "Linear Pose Estimation from Points or Lines" (PAMI 2003), sec. 2.3:
// pose from n >= 4 lines.
//
// An object line (direction v_i, point p_i) seen in the camera has direction w_i = R v_i in the
// interpretation plane P_i of its image line, spanned by the orthonormal alpha_i, gamma_i.
// Quadratic equations in the entries r_k of R: invariance of inner products (eq. 9),
// the cross product written two ways (eq. 10) and R^T R = R R^T = I (eq. 11): n (2n - 1) + 12
// equations in the 46 unknowns {rho, r_kl = r_k r_l} (eq. 2). For n >= 5 the kernel of M is
// one-dimensional and gives R directly; for n = 4 it has dimension 8 and the second step of
// sec. 2.1 (eq. 5, relations r_ii r_jk = r_ij r_ik in lambda_ab) picks the solution. The sign
// is fixed by det(R) = 1; the translation comes from the projection equations: both given points
// of each object line must lie in its interpretation plane.
//
// Image lines are given by two normalized (undistorted) points each; object lines by two
// distinct points each.
#pragma once

#include <span>

#include "artrack/core/oi.hpp"
#include "artrack/core/pose_result.hpp"

namespace artrack {

struct ObjectLine {
  Vec3 a, b;  // two distinct points on the line, object frame
};
struct ImageLine {
  Vec2 a, b;  // two distinct points on the line, normalized image coordinates
};

// M has n (2n - 1) + 12 rows of 46: more lines than this are refused (invalid_input), since
// 1000 lines would take 835 MB and give nothing 200 do not (the pose is over-determined long
// before).
inline constexpr int kMaxNllLines = 200;

// Line correspondences that passed check_lines: equal counts, 4..kMaxNllLines lines, finite,
// two distinct points per object and per image line. The overloads that take one do not check
// again (solve_lines() checks a problem once).
struct CheckedLines {
  std::span<const ObjectLine> object;
  std::span<const ImageLine> image;  // normalized
};
Status check_lines(std::span<const ObjectLine> object, std::span<const ImageLine> image,
                   CheckedLines* checked, const char** message);

PoseResult nll(std::span<const ObjectLine> object, std::span<const ImageLine> image);
PoseResult nll(const CheckedLines& lines);

// Refinement of the line reprojection error by OI with plane constraints: each given point of an
// object line is pulled onto the interpretation plane of its image line (oi_refine_projectors).
// method: nll_oi.
PoseResult nll_refine(std::span<const ObjectLine> object, std::span<const ImageLine> image,
                      const Pose& initial_cam_from_object, const OiOptions& options = {});
PoseResult nll_refine(const CheckedLines& lines, const Pose& initial_cam_from_object,
                      const OiOptions& options = {});

// The sensitivity analysis for lines (Ansar & Daniilidis 2003 sec. 3.1, n >= 5): the error of the
// linear solution x (rho = 1) is bounded by eq. 15, |x_e| <= lambda |M^+|_F |M_e|_F |x|. The paper
// leaves |M_e|_F to experiment ("complicated polynomial expressions"); here it is the expected
// value, to first order, for independent noise of standard deviation sigma (normalized image
// units) on both coordinates of both given points of every image line: M's rows are
// differentiated numerically in those 4n coordinates (J_k = dM/du_k). M^+ excludes the kernel
// direction. The Frobenius bound is loose (far above the real error on Line Simulation 1);
// `predicted` is the first-order size of eq. 14's x_e = -M^+ M_e x itself,
// lambda sigma sqrt(sum_k |M^+ J_k x|^2) / |x|, as npl_error_bound does for points.
struct NllSensitivity {
  Eigen::Matrix<double, 46, 1> x;  // the linear solution, rho = x(45) = 1 (n >= 5 lines)
  double bound = kNaN;             // eq. 15: lambda |M^+|_F |M_e|_F (relative to |x|)
  double predicted = kNaN;         // first order, relative to |x| (see above)
  bool ok = false;  // false: fewer than 5 lines, lines in parallel families (two or more
                    // directions seen twice: a larger kernel), or no rho != 0 solution
};
NllSensitivity nll_sensitivity(std::span<const ObjectLine> object, std::span<const ImageLine> image,
                               double sigma, double lambda);
// x for a rotation (x_kl = r_k r_l, rho = 1), to compare with NllSensitivity::x.
Eigen::Matrix<double, 46, 1> nll_solution_vector(const Mat3& cam_from_object_rotation);

// RMS distance, in normalized image units, of the projected object-line points to their image
// lines (+inf if a point is at or behind the camera).
double line_residual_rms(const Pose& cam_from_object, std::span<const ObjectLine> object,
                         std::span<const ImageLine> image);

}  // namespace artrack
