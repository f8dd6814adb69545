#include "artrack/core/oi.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <vector>

#include "artrack/core/absolute_orientation.hpp"
#include "artrack/core/metrics.hpp"

#include "artrack/core/option_checks.hpp"

namespace artrack {

bool OiOptions::is_valid(std::string* why) const {
  using detail::option_fails;
  if (!(max_iterations >= 1)) return option_fails(why, "max_iterations", ">= 1", max_iterations);
  if (!(relative_tolerance >= 0))
    return option_fails(why, "relative_tolerance", ">= 0", relative_tolerance);
  if (!(absolute_tolerance >= 0))
    return option_fails(why, "absolute_tolerance", ">= 0", absolute_tolerance);
  if (history != nullptr && !(history_capacity >= 0))
    return option_fails(why, "history_capacity", ">= 0", history_capacity);
  return true;
}

namespace {

// The acceleration (OiOptions::accelerate): tried when a decrease is more than this share of
// the one before it (slow linear convergence), extrapolating the last rotation increment up to
// this many times.
constexpr double kAccelerateAboveRho = 0.5;
constexpr double kMaxExtrapolation = 1024;
// Coplanar enough for the acceleration: the same planarity auto's planar path uses (solve.cpp).
constexpr double kAcceleratePlanarity = 1e-3;
// ... and the rotation still to come at which OI stops on them (radians; 0.006 degrees).
constexpr double kPlanarRotationTolerance = 1e-4;

// The acceleration is for planar targets, whose objective has the flat valley; on general
// points extrapolating can leave the basin OI's start lies in (on the Point Simulation at
// n = 4-5 more answers land in another minimum), so it is not used there.
bool is_planar(const CheckedPoints& points) {
  return points.geometry.planarity <= kAcceleratePlanarity;
}

// Per-problem constants of Lu, Hager & Mjolsness 2000 sec. 3.2, built once per call (never in the
// loop).
struct OiProblem {
  std::span<const Vec3> p;
  std::vector<Mat3> v;         // V_i = v v^T / v^T v (eq. 18)
  std::vector<double> w;       // weights: 1 (eq. 19) or 1 / d_i^2 (eq. 46)
  std::vector<Vec3> q;         // current camera points q_i = R p_i + t
  std::vector<Vec3> vq;        // their projections onto the lines of sight, V_i q_i
  Vec3 p_mean = Vec3::Zero();  // weighted centroid of the p_i
  double w_sum = 0;
  Mat3 t_factor;  // (sum w_i (I - V_i))^-1, the factor of eq. 20

  OiProblem(std::span<const Vec3> object, std::span<const Vec2> image)
      : p(object), v(object.size()), w(object.size(), 1.0), q(object.size()), vq(object.size()) {
    for (size_t i = 0; i < object.size(); ++i) {
      const Vec3 vi(image[i].x(), image[i].y(), 1.0);
      v[i] = vi * vi.transpose() / vi.squaredNorm();
    }
    update_weight_terms();
  }
  // Any orthogonal projectors: onto a line of sight (points) or an interpretation plane (lines).
  OiProblem(std::span<const Vec3> object, std::span<const Mat3> projectors)
      : p(object),
        v(projectors.begin(), projectors.end()),
        w(object.size(), 1.0),
        q(object.size()),
        vq(object.size()) {
    update_weight_terms();
  }

  void update_weight_terms() {
    Mat3 sum = Mat3::Zero();
    w_sum = 0;
    p_mean.setZero();
    for (size_t i = 0; i < p.size(); ++i) {
      sum += w[i] * (Mat3::Identity() - v[i]);
      w_sum += w[i];
      p_mean += w[i] * p[i];
    }
    p_mean /= w_sum;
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

  // Fills q and V q for (R, t); returns (weighted objective, unweighted objective eq. 19).
  std::pair<double, double> objective(const Mat3& r, const Vec3& t) {
    double weighted = 0, plain = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      q[i] = r * p[i] + t;
      vq[i] = v[i] * q[i];
      const double e = (q[i] - vq[i]).squaredNorm();
      weighted += w[i] * e;
      plain += e;
    }
    return {weighted, plain};
  }

  // The weighted objective at (R, t) with the current weights; q and V q are left as they are.
  double value(const Mat3& r, const Vec3& t) const {
    double weighted = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      const Vec3 qi = r * p[i] + t;
      weighted += w[i] * (qi - v[i] * qi).squaredNorm();
    }
    return weighted;
  }

  // Eqs. 25-26 (eq. 46 with weights): R = argmin sum w |R p + t - V q^(k)|^2.
  Mat3 rotation_step() const {
    Vec3 g_mean = Vec3::Zero();
    for (size_t i = 0; i < p.size(); ++i) g_mean += w[i] * vq[i];
    g_mean /= w_sum;
    Mat3 m = Mat3::Zero();
    for (size_t i = 0; i < p.size(); ++i)
      m += (w[i] * (vq[i] - g_mean)) * (p[i] - p_mean).transpose();  // eq. 24
    return rotation_from_cross_covariance(m);
  }

  // Sec. 3.5: weights 1 / d_i^2 from the depths of the current q_i (eq. 45-46), scaled to mean 1
  // for conditioning.
  void reweight_from_depths() {
    double sum = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      const double d = q[i].z();
      w[i] = d > 0 ? 1.0 / (d * d) : 0.0;
      sum += w[i];
    }
    if (!(sum > 0)) {
      std::fill(w.begin(), w.end(), 1.0);
    } else {
      const double scale = static_cast<double>(p.size()) / sum;
      for (double& wi : w) wi *= scale;
    }
    update_weight_terms();
  }
};

// Long (about 130 lines): one iteration loop whose stopping rules (objective, planar rotation
// rule, extrapolation) share the loop's state; each rule is commented where it acts.
// planar: coplanar object points, stopped by the planar rule (consistent weights, the rotation
// still to come); extrapolate: also extrapolate slow steps (OiOptions::accelerate).
PoseResult run_oi(OiProblem& problem, const Mat3& initial_rotation, const Vec3* initial_translation,
                  std::span<const Vec2> image_normalized, const OiOptions& options, bool planar,
                  bool extrapolate) {
  PoseResult result;
  const bool weighted = options.weighting == OiWeighting::depth;
  Mat3 r = initial_rotation;
  Vec3 t = problem.translation(r);
  if (weighted) {
    // First depths from the given pose (or from t(R0)); eq. 46 then re-estimates them from
    // q^(k) at every iteration.
    problem.objective(r, initial_translation ? *initial_translation : t);
    problem.reweight_from_depths();
    t = problem.translation(r);
  }
  auto [e, e_plain] = problem.objective(r, t);
  if (options.history && options.history_capacity > 0) options.history[0] = e_plain;
  bool converged = false;
  int it = 0;
  double previous_decrease = kNaN;
  double previous_angle = 0;  // planar targets: the last plain step's rotation angle
  bool after_jump = false;    // the last step was an extrapolation
  while (it < options.max_iterations) {
    ++it;
    const Mat3 r_before = r;
    const Vec3 t_before = t;
    r = problem.rotation_step();  // uses V q^(k) from objective()
    if (weighted) problem.reweight_from_depths();
    t = problem.translation(r);  // eq. 27
    // Planar targets: the decrease is taken with one set of weights, the previous pose's
    // objective under the weights just re-estimated (eq. 46 moves them every iteration; across
    // two sets, in a flat valley, a decrease can look like an increase and stop OI early).
    const double e_prev = planar && weighted ? problem.value(r_before, t_before) : e;
    std::tie(e, e_plain) = problem.objective(r, t);
    if (options.history && it < options.history_capacity) options.history[it] = e_plain;
    if (!std::isfinite(e)) break;
    if (e <= options.absolute_tolerance) {
      converged = true;
      break;
    }
    // OI converges linearly: successive decreases shrink by a ratio rho, so the decrease still
    // to come is about d rho / (1 - rho). Stopping on that estimate, rather than on d alone,
    // keeps slowly converging problems (planar targets, rho near 1) from stopping early.
    const double decrease = e_prev - e;
    const double angle = planar ? Eigen::AngleAxisd(r * r_before.transpose()).angle() : 0;
    if (decrease <= 0) {  // no more progress (round-off, or weights shifting the objective)
      // ... unless a planar target's rotation still moves: in its flat valley the weights'
      // shift can outweigh a real step.
      if (!planar || angle <= kPlanarRotationTolerance) {
        converged = true;
        break;
      }
      previous_decrease = kNaN;
      previous_angle = 0;
      continue;
    }
    if (extrapolate && std::isfinite(previous_decrease) &&
        decrease > kAccelerateAboveRho * previous_decrease) {
      // Slow linear convergence on a planar target: each step repeats nearly the same rotation
      // increment, crawling along the valley between the two minima of its ambiguity (rho near
      // 1; from NPL's start 8 deg off, plain OI could still be 5 deg away after 100 steps).
      // Extrapolate along it, R = exp(m w) R_(k-1) with w = log(R_k R_(k-1)^T), m = 2, 4, ...,
      // t = t(R) by eq. 20, and keep the lowest objective: only a decrease is accepted, so
      // E still never increases (eq. 32). The rate is then estimated afresh.
      const Eigen::AngleAxisd step(r * r_before.transpose());
      const Vec3 w = step.angle() * step.axis();
      Mat3 best_r = r;
      Vec3 best_t = t;
      double best_e = e;
      for (double m = 2; m <= kMaxExtrapolation; m *= 2) {
        const Mat3 rm = Eigen::AngleAxisd(m * w.norm(), w.normalized()).toRotationMatrix() * r_before;
        const Vec3 tm = problem.translation(rm);
        const double em = problem.objective(rm, tm).first;
        if (!(em < best_e)) break;
        if (options.rival_rotation &&
            rotation_error_rad(*options.rival_rotation, rm) <
                rotation_error_rad(initial_rotation, rm))
          break;  // leaving the start's basin for the rival minimum's
        best_r = rm;
        best_t = tm;
        best_e = em;
      }
      if (best_e < e) {
        r = best_r;
        t = best_t;
        std::tie(e, e_plain) = problem.objective(r, t);  // q, V q of the accepted pose
        if (options.history && it < options.history_capacity) options.history[it] = e_plain;
        previous_decrease = kNaN;
        previous_angle = 0;
        after_jump = true;
        continue;
      }
      problem.objective(r, t);  // the plain step's q, V q again
    }
    if (after_jump) {
      // The first plain step after a jump is still large (the jump left the iteration's own
      // path): the rate is estimated from the two steps after it.
      after_jump = false;
      continue;
    }
    if (std::isfinite(previous_decrease)) {
      const double rho = std::clamp(decrease / previous_decrease, 0.0, 0.999);
      // In a planar target's flat valley a small share of the objective can still be degrees of
      // rotation: there the rotation still to come, estimated the same way from the ratio of
      // the last two steps' angles, must be small too.
      double rotation_left = 0;
      if (planar) {
        const double rho_angle =
            previous_angle > 0 ? std::clamp(angle / previous_angle, 0.0, 0.999) : 0.999;
        rotation_left = angle * rho_angle / (1 - rho_angle);
      }
      if (decrease * rho / (1 - rho) <= options.relative_tolerance * e &&
          rotation_left <= kPlanarRotationTolerance) {
        converged = true;
        break;
      }
    }
    previous_decrease = decrease;
    previous_angle = angle;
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
  if (!image_normalized.empty()) finish_result(result, problem.p, image_normalized);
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

PoseResult oi_refine_projectors(std::span<const Vec3> object, std::span<const Mat3> projectors,
                                const Pose& initial_cam_from_object, const OiOptions& options) {
  PoseResult result;
  if (object.size() != projectors.size() || object.size() < 3 || !options.is_valid() ||
      !initial_cam_from_object.is_finite()) {
    result.message = "invalid input to OI";
    return result;
  }
  OiProblem problem(object, projectors);
  return run_oi(problem, initial_cam_from_object.rotation, &initial_cam_from_object.translation, {},
                options, false, false);
}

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
  result.method = Method::oi;
  result.status = check_correspondences(object, image_normalized, 3, &result.message);
  if (!result.ok()) return result;
  return oi(CheckedPoints{object, image_normalized, classify_points(object)}, options);
}

PoseResult oi(const CheckedPoints& points, const OiOptions& options) {
  const std::span<const Vec3> object = points.object;
  const std::span<const Vec2> image_normalized = points.image;
  PoseResult result;
  result.method = Method::oi;
  if (!options.is_valid()) {
    result.status = Status::invalid_input;
    result.message = "invalid OI options";
    return result;
  }
  OiProblem problem(object, image_normalized);
  result = run_oi(problem, weak_perspective_rotation(problem, image_normalized), nullptr,
                  image_normalized, options, options.accelerate && is_planar(points),
                  options.accelerate && is_planar(points));
  result.method = Method::oi;
  return result;
}

PoseResult oi_refine(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                     const Pose& initial_cam_from_object, const OiOptions& options) {
  PoseResult result;
  result.method = Method::oi;
  result.status = check_correspondences(object, image_normalized, 3, &result.message);
  if (!result.ok()) return result;
  return oi_refine(CheckedPoints{object, image_normalized, classify_points(object)}, initial_cam_from_object, options);
}

PoseResult oi_refine(const CheckedPoints& points, const Pose& initial_cam_from_object,
                     const OiOptions& options) {
  const std::span<const Vec3> object = points.object;
  const std::span<const Vec2> image_normalized = points.image;
  PoseResult result;
  result.method = Method::oi;
  if (!options.is_valid() || !initial_cam_from_object.is_finite()) {
    result.status = Status::invalid_input;
    result.message = "invalid OI options or initial pose";
    return result;
  }
  OiProblem problem(object, image_normalized);
  // Only the rotation is used: t follows from eq. 20, as in sec. 3.4 ("compute t^(0)").
  // The initial translation sets the first depth weights when weighting is on.
  result = run_oi(problem, initial_cam_from_object.rotation,
                  &initial_cam_from_object.translation, image_normalized, options,
                  options.accelerate && is_planar(points),
                  options.accelerate && is_planar(points));
  result.method = Method::oi;
  return result;
}

}  // namespace artrack
