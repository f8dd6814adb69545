// NPL: Ansar & Daniilidis, "Linear Pose Estimation from Points or Lines" (PAMI 2003; docs/DESIGN.md
// lists the papers), sec. 2.1-2.2 and 3.2.
//
// Unknowns: the depth scalings t_i with camera point t_i p_i, p_i = (x_i, y_i, 1). The rigidity
// constraints b_ij = t_i^2 p_ii + t_j^2 p_jj - 2 t_i t_j p_ij (eq. 7, p_ij = p_i . p_j) are
// linearized with t_ij = t_i t_j (eq. 2) into M x = 0 (eq. 8). Ker(M) has dimension n + 1 and
// its explicit basis (sec. 3.2) replaces the first SVD: with rho = 1,
//   t_ii = lambda_i / p_ii,  t_jk = (lambda_j + lambda_k - b_jk) / (2 p_jk).
// The relations t_ii t_jk = t_ij t_ik (the n^2 (n-1) / 2 constraints of sec. 2.2) are linear in
// lambda_ab = lambda_a lambda_b (eq. 5); their null vector (the second SVD) gives the lambda,
// hence the depths, and absolute orientation gives the pose. Works for coplanar points (Point
// Experiment 3).
//
// The second system has O(n^3) rows and O(n^2) columns, so its cost grows steeply with n: above
// `max_linear_points` a well-spread subset is used for the linear step (farthest-point
// sampling in the object), and the result says so (points_used < n, message).
#pragma once

#include <string>

#include <span>
#include <vector>

#include "artrack/core/pose_result.hpp"

namespace artrack {

struct NplOptions {
  int max_linear_points = 8;
  // If set, receives the recovered depth scalings t_i (camera point = t_i (x_i, y_i, 1)) of the
  // points of the linear step, in object units; 0 for a point left out. For the sensitivity
  // analysis (npl_sensitivity.hpp).
  std::vector<double>* depths = nullptr;
  // Assumed image noise (standard deviation, normalized units): if > 0, the result's
  // predicted_error holds the bound of sec. 3.2 on |x_e| / |x| (lambda = 2).
  double assumed_noise = 0;
  // False, and the field and its allowed range in *why, for options out of range.
  bool is_valid(std::string* why = nullptr) const;
};

PoseResult npl(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
               const NplOptions& options = {});
// The same on points already checked (check_points): no second check.
PoseResult npl(const CheckedPoints& points, const NplOptions& options = {});

}  // namespace artrack
