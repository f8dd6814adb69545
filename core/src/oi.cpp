#include "artrack/core/oi.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <vector>

#include "artrack/core/absolute_orientation.hpp"

namespace artrack {

bool OiOptions::is_valid() const {
  return max_iterations >= 1 && relative_tolerance >= 0 && absolute_tolerance >= 0 &&
         (history == nullptr || history_capacity >= 0);
}

namespace {

// Per-problem constants of paper 001 sec. 3.2, built once per call (never in the loop).
struct OiProblem {
  std::span<const Vec3> p;
  std::vector<Mat3> v;      // V_i = v v^T / v^T v (eq. 18)
  std::vector<double> w;    // weights: 1 (eq. 19) or 1 / d_i^2 (eq. 46)
  std::vector<Vec3> q;      // scratch: current camera points
  Mat3 t_factor;            // (sum w_i (I - V_i))^-1, the factor of eq. 20

  OiProblem(std::span<const Vec3> object, std::span<const Vec2> image)
      : p(object), v(object.size()), w(object.size(), 1.0), q(object.size()) {
    for (size_t i = 0; i < object.size(); ++i) {
      const Vec3 vi(image[i].x(), image[i].y(), 1.0);
      v[i] = vi * vi.transpose() / vi.squaredNorm();
    }
    update_translation_factor();
  }

  void update_translation_factor() {
    Mat3 sum = Mat3::Zero();
    for (size_t i = 0; i < p.size(); ++i) sum += w[i] * (Mat3::Identity() - v[i]);
    t_factor = sum.inverse();  // positive definite unless all points share one ray (eq. 21)
  }

  // Eq. 20 (weighted form): t(R) = -(sum w (I - V))^-1 sum w (I - V) R p.
  Vec3 translation(const Mat3& r) const {
    Vec3 sum = Vec3::Zero();
    for (size_t i = 0; i < p.size(); ++i) {
      const Vec3 rp = r * p[i];
      sum += w[i] * (rp - v[i] * rp);
    }
    return -(t_factor * sum);
  }

  // Fills q = R p + t and returns (weighted objective, unweighted objective eq. 19).
  std::pair<double, double> objective(const Mat3& r, const Vec3& t) {
    double weighted = 0, plain = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      q[i] = r * p[i] + t;
      const double e = (q[i] - v[i] * q[i]).squaredNorm();
      weighted += w[i] * e;
      plain += e;
    }
    return {weighted, plain};
  }

  // Eqs. 25-26 (eq. 46 with weights): R = argmin sum w |R p + t - V q^(k)|^2.
  Mat3 rotation_step() const {
    double wsum = 0;
    Vec3 p_mean = Vec3::Zero(), g_mean = Vec3::Zero();
    for (size_t i = 0; i < p.size(); ++i) {
      wsum += w[i];
      p_mean += w[i] * p[i];
      g_mean += w[i] * (v[i] * q[i]);
    }
    p_mean /= wsum;
    g_mean /= wsum;
    Mat3 m = Mat3::Zero();
    for (size_t i = 0; i < p.size(); ++i)
      m += w[i] * (v[i] * q[i] - g_mean) * (p[i] - p_mean).transpose();  // eq. 24
    return rotation_from_cross_covariance(m);
  }

  // Sec. 3.5: weights from the current depths, scaled to mean 1 for conditioning.
  void reweight(const Mat3& r, const Vec3& t) {
    double sum = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      const double d = (r * p[i] + t).z();
      w[i] = d > 0 ? 1.0 / (d * d) : 0.0;
      sum += w[i];
    }
    if (!(sum > 0)) {
      std::fill(w.begin(), w.end(), 1.0);
    } else {
      const double scale = static_cast<double>(p.size()) / sum;
      for (double& wi : w) wi *= scale;
    }
    update_translation_factor();
  }
};

PoseResult run_oi(OiProblem& problem, const Mat3& initial_rotation, const Vec3* initial_translation,
                  std::span<const Vec2> image_normalized, const OiOptions& options) {
  PoseResult result;
  const bool weighted = options.weighting == OiWeighting::depth;
  Mat3 r = initial_rotation;
  Vec3 t = problem.translation(r);
  if (weighted) {
    problem.reweight(r, initial_translation ? *initial_translation : t);
    t = problem.translation(r);
  }
  auto [e, e_plain] = problem.objective(r, t);
  if (options.history && options.history_capacity > 0) options.history[0] = e_plain;
  bool converged = false;
  int it = 0;
  while (it < options.max_iterations) {
    ++it;
    r = problem.rotation_step();  // uses q = R^(k) p + t^(k) from objective()
    if (weighted) problem.reweight(r, problem.translation(r));
    t = problem.translation(r);  // eq. 27
    const double e_prev = e;
    std::tie(e, e_plain) = problem.objective(r, t);
    if (options.history && it < options.history_capacity) options.history[it] = e_plain;
    if (!std::isfinite(e)) break;
    if (e <= options.absolute_tolerance ||
        std::abs(e_prev - e) <= options.relative_tolerance * e_prev) {
      converged = true;
      break;
    }
  }
  result.cam_from_object = Pose(r, t);
  result.iterations = it;
  result.objective = e;
  result.points_used = static_cast<int>(problem.p.size());
  if (converged) {
    result.status = Status::ok;
  } else {
    result.status = Status::not_converged;
    result.message = std::isfinite(e) ? "OI hit its iteration cap" : "OI diverged";
  }
  finish_result(result, problem.p, image_normalized);
  return result;
}

Mat3 weak_perspective_rotation(const OiProblem& problem, std::span<const Vec2> image) {
  // Sec. 3.4: the image points v_i themselves are the first hypothesized scene points, so the
  // first rotation solves absolute orientation between p_i and v_i (eq. 37-39).
  const size_t n = problem.p.size();
  Vec3 p_mean = Vec3::Zero(), v_mean = Vec3::Zero();
  for (size_t i = 0; i < n; ++i) {
    p_mean += problem.p[i];
    v_mean += Vec3(image[i].x(), image[i].y(), 1.0);
  }
  p_mean /= static_cast<double>(n);
  v_mean /= static_cast<double>(n);
  Mat3 m = Mat3::Zero();
  for (size_t i = 0; i < n; ++i)
    m += (Vec3(image[i].x(), image[i].y(), 1.0) - v_mean) * (problem.p[i] - p_mean).transpose();
  return rotation_from_cross_covariance(m);
}

}  // namespace

Vec3 oi_translation(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                    const Mat3& cam_from_object_rotation) {
  const OiProblem problem(object, image_normalized);
  return problem.translation(cam_from_object_rotation);
}

Pose oi_weak_perspective_start(std::span<const Vec3> object,
                               std::span<const Vec2> image_normalized) {
  OiProblem problem(object, image_normalized);
  const Mat3 r = weak_perspective_rotation(problem, image_normalized);
  return Pose(r, problem.translation(r));  // eq. 41
}

PoseResult oi(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
              const OiOptions& options) {
  PoseResult result;
  result.status = check_correspondences(object, image_normalized, 3, &result.message);
  if (!result.ok()) return result;
  if (!options.is_valid()) {
    result.status = Status::invalid_input;
    result.message = "invalid OI options";
    return result;
  }
  OiProblem problem(object, image_normalized);
  return run_oi(problem, weak_perspective_rotation(problem, image_normalized), nullptr,
                image_normalized, options);
}

PoseResult oi_refine(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                     const Pose& initial_cam_from_object, const OiOptions& options) {
  PoseResult result;
  result.status = check_correspondences(object, image_normalized, 3, &result.message);
  if (!result.ok()) return result;
  if (!options.is_valid() || !initial_cam_from_object.is_finite()) {
    result.status = Status::invalid_input;
    result.message = "invalid OI options or initial pose";
    return result;
  }
  OiProblem problem(object, image_normalized);
  // Only the rotation is used: t follows from eq. 20, as in sec. 3.4 ("compute t^(0)").
  // The initial translation sets the first depth weights when weighting is on.
  return run_oi(problem, initial_cam_from_object.rotation, &initial_cam_from_object.translation,
                image_normalized, options);
}

}  // namespace artrack
