// POS and POSIT: DeMenthon & Davis, "Model-Based Object Pose in 25 Lines of Code" (IJCV 1995;
// docs/DESIGN.md lists the papers).
//
// POS (sec. 8) solves A I = x', A J = y' (eq. 11) with the object matrix B = pinv(A) (eq. 12),
// where row i of A is M0Mi, the vector from the reference point M0 (the first object point) to
// point i. POSIT (sec. 10) iterates POS with the SOP corrections eps_i = M0Mi . k / Z0 (eq. 4),
// so that x_i (1 + eps_i) are the scaled orthographic projections (eqs. 9-10).
//
// Preconditions: >= 4 points, NOT coplanar (A must have rank 3; sec. 8). Coplanar input is
// reported as Status::degenerate: use planar_pose() instead. Image points are normalized
// (focal length 1), so Z0 = 1 / s and t = (x0, y0, 1) / s.
#pragma once

#include <string>

#include <span>
#include <vector>

#include "artrack/core/pose_result.hpp"

namespace artrack {

// Step 0 of sec. 10: computed once per model and reused for every frame.
struct PositModel {
  Status status = Status::invalid_input;
  const char* message = "";
  Vec3 reference_point = Vec3::Zero();                     // M0, the first object point
  std::vector<Vec3> object_vectors;                        // M0Mi for i = 1..n-1
  Eigen::Matrix<double, 3, Eigen::Dynamic> object_matrix;  // B = pinv(A), 3 x (n-1)

  static PositModel build(std::span<const Vec3> object);
  int size() const { return static_cast<int>(object_vectors.size()) + 1; }
};

enum class PositStop {
  quantized,  // stop when the quantized SOP image stops changing (Appendix A, sec. 16)
  epsilon,    // stop when max |eps_i(n) - eps_i(n-1)| < epsilon_threshold (sec. 10, step 4)
};

struct PositOptions {
  int max_iterations = 100;
  PositStop stop = PositStop::epsilon;
  double epsilon_threshold = 1e-9;
  // Pixels per normalized unit for the quantized rule (the focal length in pixels): SOP points
  // are compared after rounding x * quantization_scale to integers.
  double quantization_scale = 1000.0;
  // Warm start (sec. 7): the previous frame's pose gives the initial eps_i. Null: eps_i = 0.
  const Pose* warm_start = nullptr;
  // Keep the rotation exactly as POS builds it (rows i, j, i x j, as Appendix A prints it)
  // instead of orthonormalizing it (sec. 10 step 5). For reproducing the paper only.
  bool raw_rotation = false;

  // False, and the field and its allowed range in *why, for options out of range.
  bool is_valid(std::string* why = nullptr) const;
};

// POSIT for a prepared model. `image_normalized` has one point per model point, in model order.
PoseResult posit(const PositModel& model, std::span<const Vec2> image_normalized,
                 const PositOptions& options = {});
// Convenience: builds the model each call.
PoseResult posit(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                 const PositOptions& options = {});

// One POS step with eps = 0 (sec. 8): the deformation G for a candidate correspondence, used
// to rank correspondences (sec. 12). Returns NaN when A I = x' cannot be solved.
double pos_deformation(const PositModel& model, std::span<const Vec2> image_normalized);

namespace detail {
// Sec. 12: G = |I.J| + |I.I - J.J|, divided by s^2 = ((|I| + |J|) / 2)^2 so that it does not
// depend on the distance. NaN when I or J vanishes.
double pos_deformation(const Vec3& i_vec, const Vec3& j_vec);
// The nearest orthonormal rotation with rows close to the unit vectors i and j (sec. 10 step 5).
Mat3 rotation_from_rows(const Vec3& i, const Vec3& j);
}  // namespace detail

}  // namespace artrack
