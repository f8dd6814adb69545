// Error prediction for NPL (Ansar & Daniilidis 2003 sec. 3.2 and 4.3): six points, 200 trials per
// noise level from 0.5 to 5 px (Point Simulation geometry, translation within half the scene
// depth).
#include <gtest/gtest.h>

#include <cstdio>

#include "artrack/core/npl.hpp"
#include "artrack/core/npl_sensitivity.hpp"
#include "artrack/core/synthetic.hpp"
#include "matchers.hpp"

namespace artrack {
namespace {

struct Shares {
  double exact_lambda1 = 0, exact_lambda2 = 0, predicted_lambda2 = 0, predicted_mean_ratio = 0;
  double frobenius_lambda1 = 0, frobenius_lambda2 = 0;  // eq. 16's bound with the exact M_e
  double frobenius_mean_ratio = 0;                      // real / bound (lambda = 1)
  double norm_lambda1 = 0, norm_lambda2 = 0;  // |x_n| (exact M_e) bounding each component
  int trials = 0;
};

Shares run(double sigma_px) {
  synthetic::Rng rng(400);
  int n = 0, e1 = 0, e2 = 0, p2 = 0, f1 = 0, f2 = 0, v1 = 0, v2 = 0;
  double ratio = 0, f_ratio = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const auto problem = synthetic::point_simulation(rng, 6, sigma_px);
    std::vector<Vec2> truth;
    std::vector<double> true_depths;
    for (const Vec3& x : problem.object) {
      const Vec3 q = problem.cam_from_object * x;
      truth.push_back(q.head<2>() / q.z());
      true_depths.push_back(q.z());
    }
    std::vector<double> depths;
    NplOptions options;
    options.depths = &depths;
    if (!npl(problem.object, problem.image_normalized, options).ok()) continue;
    bool all_positive = true;
    for (double d : depths) all_positive = all_positive && d > 0;
    if (!all_positive) continue;
    // The real error of x (x_ij = t_i t_j) from the ground truth.
    const double real = (npl_solution_vector(true_depths) - npl_solution_vector(depths)).norm();
    const auto b1 =
        npl_error_bound_exact(problem.object, problem.image_normalized, depths, truth, 1);
    const auto b2 =
        npl_error_bound_exact(problem.object, problem.image_normalized, depths, truth, 2);
    const auto p = npl_error_bound(problem.object, problem.image_normalized, depths,
                                   sigma_px / problem.camera.fx, 2);
    const auto fb1 = npl_error_bound_exact(problem.object, problem.image_normalized, depths, truth,
                                           1, NormalPart::frobenius);
    const auto fb2 = npl_error_bound_exact(problem.object, problem.image_normalized, depths, truth,
                                           2, NormalPart::frobenius);
    const auto vn1 = npl_error_bound_exact(problem.object, problem.image_normalized, depths, truth,
                                           1, NormalPart::vector_norm);
    const auto vn2 = npl_error_bound_exact(problem.object, problem.image_normalized, depths, truth,
                                           2, NormalPart::vector_norm);
    v1 += real > vn1.total;
    v2 += real > vn2.total;
    ++n;
    f1 += real > fb1.total;
    f2 += real > fb2.total;
    f_ratio += real / fb1.total;
    e1 += real > b1.total;
    e2 += real > b2.total;
    p2 += real > p.total;
    ratio += real / (p.total / 2);  // against the lambda = 1 scale
  }
  std::printf("[ measured ] sigma %.1f px, %d trials: underestimated, exact M_e, x_n as a vector "
              "%.1f %% / %.1f %% (lambda 1 / 2); eq. 16's Frobenius bound %.1f %% / %.1f %% "
              "(real/bound %.3f); |x_n| per component %.1f %% / %.1f %%; from the noise level "
              "%.1f %% (lambda 2, real/predicted %.2f)\n",
              sigma_px, n, 100.0 * e1 / n, 100.0 * e2 / n, 100.0 * f1 / n, 100.0 * f2 / n,
              f_ratio / n, 100.0 * v1 / n, 100.0 * v2 / n, 100.0 * p2 / n, ratio / n);
  return {100.0 * e1 / n,     100.0 * e2 / n,     100.0 * p2 / n, ratio / n,
          100.0 * f1 / n,     100.0 * f2 / n,     f_ratio / n,    100.0 * v1 / n,
          100.0 * v2 / n,     n};
}

// The paper's share at lambda = 1, as the named ceiling for our share.
constexpr double kSec43Lambda1Percent = 4.5;

// Measured: with M_e known exactly (the paper's sec. 4.3 protocol) and x_n taken as the exact
// vector, eqs. 16-21 underestimate 73-78 % (lambda = 1) and 43-47 % (lambda = 2) of the errors,
// against the paper's 4.5 % and 1 %; the paper's figures fit the reading where x_n enters
// eq. 19 through its norm (next test). The prediction from an assumed noise level, which propagates the noise through M^+ to every
// component of x, is a usable error estimate: real / predicted(lambda = 1) is 0.92-0.97 on
// average and lambda = 2 underestimates 8-10 % of the errors.
TEST(NplSensitivity, PredictionFromTheNoiseLevelEstimatesTheErrorOfX) {
  for (double sigma : {0.5, 2.0, 5.0}) {
    const Shares s = run(sigma);
    EXPECT_GT(s.predicted_mean_ratio, 0.7) << sigma;
    EXPECT_LT(s.predicted_mean_ratio, 1.4) << sigma;
    EXPECT_LT(s.predicted_lambda2, 15.0) << sigma;
    // Recorded, not claimed: the exact-M_e bound of the paper, as implemented here.
    EXPECT_LT(s.exact_lambda2, s.exact_lambda1);
  }
}

// The sec. 4.3 experiment itself, pooled over ten noise levels 0.5-5 px (200 trials each), under
// the three readings of "calculate x_n using [the exact M_e]" (npl_sensitivity.hpp). The
// paper: 4.5 % (lambda = 1) and 1 % (lambda = 2) of the errors underestimated. Measured: x_n
// as the exact vector 73-78 % / 43-47 % (not the paper's figures); eq. 16's Frobenius bound
// 0 % / 0 % (100x the real error); |x_n| bounding each of its components in eq. 19: 0.4 % /
// 0.1 % (rare, and rarer for lambda = 2, as in the paper, though fewer than its 4.5 % / 1 %).
TEST(NplSensitivity, Section43UnderestimatesRarelyWhenXnEntersEq19ByItsNorm) {
  double u1 = 0, u2 = 0;
  int trials = 0;
  for (int level = 1; level <= 10; ++level) {
    const Shares s = run(0.5 * level);
    u1 += s.norm_lambda1 * s.trials;
    u2 += s.norm_lambda2 * s.trials;
    trials += s.trials;
  }
  u1 /= trials;
  u2 /= trials;
  std::printf("[ measured ] sec. 4.3 pooled, %d trials: underestimated %.2f %% (lambda 1), "
              "%.2f %% (lambda 2); the paper: 4.5 %% and 1 %%\n",
              trials, u1, u2);
  EXPECT_LT(u1, kSec43Lambda1Percent);
  EXPECT_LE(u2, u1);
}

TEST(NplSensitivity, NplReportsItsPredictedErrorWhenGivenANoiseLevel) {
  synthetic::Rng rng(401);
  const auto problem = synthetic::point_simulation(rng, 6, 1.0);
  NplOptions options;
  options.assumed_noise = 1.0 / 1500;
  const PoseResult r = npl(problem.object, problem.image_normalized, options);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(std::isfinite(r.predicted_error));
  EXPECT_GT(r.predicted_error, 0);
  EXPECT_LT(r.predicted_error, 0.1);
  EXPECT_FALSE(std::isfinite(npl(problem.object, problem.image_normalized).predicted_error));
}

}  // namespace
}  // namespace artrack
