#include "artrack/core/posit.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

#include "artrack/core/option_checks.hpp"

namespace artrack {

bool PositOptions::is_valid(std::string* why) const {
  using detail::option_fails;
  if (!(max_iterations >= 1)) return option_fails(why, "max_iterations", ">= 1", max_iterations);
  if (!(epsilon_threshold >= 0))
    return option_fails(why, "epsilon_threshold", ">= 0", epsilon_threshold);
  if (!(quantization_scale > 0))
    return option_fails(why, "quantization_scale", "> 0", quantization_scale);
  return true;
}

PositModel PositModel::build(std::span<const Vec3> object) {
  PositModel model;
  if (object.size() < 4) {
    model.status = Status::too_few;
    model.message = "POSIT needs at least 4 points";
    return model;
  }
  for (const Vec3& p : object) {
    if (!p.allFinite()) {
      model.message = "object point is not finite (NaN or inf)";
      return model;
    }
  }
  const GeometryInfo info = classify_points(object);
  if (info.geometry == PointGeometry::coincident) {
    model.status = Status::degenerate;
    model.message = "all object points are equal";
    return model;
  }
  if (info.geometry == PointGeometry::collinear) {
    model.status = Status::degenerate;
    model.message = "object points are collinear";
    return model;
  }
  if (info.geometry == PointGeometry::coplanar) {
    // Sec. 8: A has rank 2 for coplanar points and POS is undetermined; planar_pose (the
    // homography's two minima, planar.hpp) handles this case.
    model.status = Status::degenerate;
    model.message = "object points are coplanar: POSIT needs non-coplanar points (use planar)";
    return model;
  }
  const int m = static_cast<int>(object.size()) - 1;
  model.reference_point = object[0];
  Eigen::Matrix<double, Eigen::Dynamic, 3> a(m, 3);
  model.object_vectors.resize(m);
  for (int i = 0; i < m; ++i) {
    model.object_vectors[i] = object[i + 1] - object[0];
    a.row(i) = model.object_vectors[i].transpose();
  }
  // B = pinv(A) = (A^T A)^-1 A^T for a rank-3 A (eq. 12).
  const Mat3 ata = a.transpose() * a;
  model.object_matrix = ata.ldlt().solve(a.transpose());
  if (!model.object_matrix.allFinite()) {
    model.status = Status::degenerate;
    model.message = "object matrix is singular";
    return model;
  }
  model.status = Status::ok;
  return model;
}

namespace detail {

double pos_deformation(const Vec3& i_vec, const Vec3& j_vec) {
  const double s1 = i_vec.norm(), s2 = j_vec.norm();
  const double s = (s1 + s2) / 2;
  if (!(s > 0)) return kNaN;
  return (std::abs(i_vec.dot(j_vec)) + std::abs(s1 * s1 - s2 * s2)) / (s * s);
}

// Rows i and j are unit vectors that POS only makes approximately orthogonal. Sec. 10 step 5
// renormalizes by k' = k/|k|, j' = k' x i, which keeps i exact and puts the whole correction on
// j. Rotating i and j apart by the same angle in their plane instead gives the nearest
// orthonormal pair, treats both rows alike, and costs no SVD.
Mat3 rotation_from_rows(const Vec3& i, const Vec3& j) {
  Vec3 a = i + j, b = i - j;
  const double na = a.norm(), nb = b.norm();
  if (!(na > 0) || !(nb > 0)) return Mat3::Constant(kNaN);
  a /= na;
  b /= nb;
  constexpr double kInvSqrt2 = 0.70710678118654752440;
  const Vec3 r1 = (a + b) * kInvSqrt2, r2 = (a - b) * kInvSqrt2;
  Mat3 r;
  r.row(0) = r1.transpose();
  r.row(1) = r2.transpose();
  r.row(2) = r1.cross(r2).transpose();
  return r;
}

}  // namespace detail

// Long (about 140 lines): kept as one loop numbered as DeMenthon & Davis 1995's listing (steps
// 1-5), so that it can be read beside the paper.
PoseResult posit(const PositModel& model, std::span<const Vec2> image_normalized,
                 const PositOptions& options) {
  PoseResult result;
  result.method = Method::posit;
  if (model.status != Status::ok) {
    result.status = model.status;
    result.message = model.message;
    return result;
  }
  if (!options.is_valid()) {
    result.message = "invalid POSIT options";
    return result;
  }
  const int n = model.size();
  if (static_cast<int>(image_normalized.size()) != n) {
    result.message = "object_points and image_points differ in length";
    return result;
  }
  for (const Vec2& p : image_normalized) {
    if (!p.allFinite()) {
      result.message = "image point is not finite (NaN or inf)";
      return result;
    }
  }
  const int m = n - 1;
  const Vec2 x0 = image_normalized[0];
  const double q_scale = options.quantization_scale;

  // Step 1: eps_i = 0, or (sec. 7) the previous frame's eps_i = M0Mi . k / Z0.
  Eigen::VectorXd eps = Eigen::VectorXd::Zero(m);
  if (options.warm_start) {
    const Pose& prev = *options.warm_start;
    const double z0 = (prev * model.reference_point).z();
    if (z0 > 0 && prev.is_finite()) {
      const Vec3 k = prev.rotation.row(2).transpose();
      for (int i = 0; i < m; ++i) eps(i) = model.object_vectors[i].dot(k) / z0;
    }
  }

  Eigen::VectorXd xs(m), ys(m);
  Eigen::VectorXi sop_q(2 * m), prev_sop_q(2 * m);
  Vec3 i_vec, j_vec, i_unit, j_unit, k_raw;
  double s1 = 0, s2 = 0, z0 = 0;
  bool converged = false;
  int it = 1;
  for (;; ++it) {
    // Step 2: the SOP image x_i (1 + eps_i) relative to the reference point (eqs. 9-10).
    for (int i = 0; i < m; ++i) {
      const Vec2& xi = image_normalized[i + 1];
      xs(i) = xi.x() * (1 + eps(i)) - x0.x();
      ys(i) = xi.y() * (1 + eps(i)) - x0.y();
    }
    bool sop_unchanged = false;
    if (options.stop == PositStop::quantized) {
      // Appendix A: quantize the SOP image in pixels; stop once it equals the previous one.
      for (int i = 0; i < m; ++i) {
        const Vec2& xi = image_normalized[i + 1];
        sop_q(2 * i) = static_cast<int>(std::lround(xi.x() * (1 + eps(i)) * q_scale));
        sop_q(2 * i + 1) = static_cast<int>(std::lround(xi.y() * (1 + eps(i)) * q_scale));
      }
      sop_unchanged = it > 1 && sop_q == prev_sop_q;
      prev_sop_q = sop_q;
    }
    // POS, eq. 12: I = B x', J = B y'; s = (|I| + |J|) / 2; Z0 = f / s with f = 1.
    i_vec = model.object_matrix * xs;
    j_vec = model.object_matrix * ys;
    s1 = i_vec.norm();
    s2 = j_vec.norm();
    if (!(s1 > 0) || !(s2 > 0) || !std::isfinite(s1 + s2)) {
      result.status = Status::not_converged;
      result.message = "POSIT diverged (I or J vanished)";
      result.iterations = it;
      return result;
    }
    i_unit = i_vec / s1;
    j_unit = j_vec / s2;
    k_raw = i_unit.cross(j_unit);  // step 3: k = i x j, as Appendix A (not renormalized)
    z0 = 2.0 / (s1 + s2);
    // Step 3: new eps_i = M0Mi . k / Z0 (eq. 4); step 4: stop when they no longer change.
    double max_change = 0;
    for (int i = 0; i < m; ++i) {
      const double e = model.object_vectors[i].dot(k_raw) / z0;
      max_change = std::max(max_change, std::abs(e - eps(i)));
      eps(i) = e;
    }
    if (options.stop == PositStop::epsilon ? max_change < options.epsilon_threshold
                                           : sop_unchanged) {
      converged = true;
      break;
    }
    if (it >= options.max_iterations) break;
  }

  Mat3 rotation;
  if (options.raw_rotation) {
    rotation.row(0) = i_unit.transpose();
    rotation.row(1) = j_unit.transpose();
    rotation.row(2) = k_raw.transpose();
  } else {
    rotation = detail::rotation_from_rows(i_unit, j_unit);  // step 5
  }
  // Step 5: OM0 = Om0 / s is the camera position of M0; shift to the object's own origin.
  const Vec3 cam_m0 = Vec3(x0.x(), x0.y(), 1.0) * z0;
  result.cam_from_object = Pose(rotation, cam_m0 - rotation * model.reference_point);
  result.deformation = detail::pos_deformation(i_vec, j_vec);  // sec. 12
  result.iterations = it;
  result.points_used = n;
  if (converged) {
    result.status = Status::ok;
  } else {
    result.status = Status::not_converged;
    result.message = "POSIT hit its iteration cap without converging";
  }
  // Residual over the model points, and the check that the pose did not land behind the
  // camera (POSIT can converge to such a pose when depths vary as much as the distance).
  double sum = 0;
  bool in_front = true;
  for (int i = 0; i < n; ++i) {
    const Vec3 p =
        i == 0 ? model.reference_point : Vec3(model.reference_point + model.object_vectors[i - 1]);
    const Vec3 q = result.cam_from_object * p;
    if (!(q.z() > 0)) {
      in_front = false;
      break;
    }
    sum += (q.head<2>() / q.z() - image_normalized[i]).squaredNorm();
  }
  if (!in_front) {
    result.residual_rms = std::numeric_limits<double>::infinity();
    result.status = Status::not_converged;
    result.message = "POSIT landed on a pose with points behind the camera";
  } else {
    result.residual_rms = std::sqrt(sum / n);
    if (result.ok() && implausible_residual(result.residual_rms, image_normalized)) {
      // A converged POSIT can still sit on a wrong fixed point when depths vary as much as
      // the distance (Ansar & Daniilidis 2003's Point Simulation).
      result.status = Status::not_converged;
      result.message = "POSIT converged to a wrong pose (residual far above any noise level)";
    }
  }
  return result;
}

PoseResult posit(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                 const PositOptions& options) {
  return posit(PositModel::build(object), image_normalized, options);
}

double pos_deformation(const PositModel& model, std::span<const Vec2> image_normalized) {
  if (model.status != Status::ok || static_cast<int>(image_normalized.size()) != model.size())
    return kNaN;
  const int m = model.size() - 1;
  Vec3 i_vec = Vec3::Zero(), j_vec = Vec3::Zero();
  const Vec2 x0 = image_normalized[0];
  for (int i = 0; i < m; ++i) {
    const Vec2 d = image_normalized[i + 1] - x0;
    i_vec += model.object_matrix.col(i) * d.x();
    j_vec += model.object_matrix.col(i) * d.y();
  }
  return detail::pos_deformation(i_vec, j_vec);
}

}  // namespace artrack
