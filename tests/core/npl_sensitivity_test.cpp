// Error prediction for NPL (paper 000 sec. 3.2 and 4.3): six points, 200 trials per noise level
// from 0.5 to 5 px (Point Simulation geometry, translation within half the scene depth).
#include <gtest/gtest.h>

#include "artrack/core/npl.hpp"
#include "artrack/core/npl_sensitivity.hpp"
#include "artrack/core/synthetic.hpp"
#include "matchers.hpp"

namespace artrack {
namespace {

struct Shares {
  double exact_lambda1 = 0, exact_lambda2 = 0, predicted_lambda2 = 0, predicted_mean_ratio = 0;
};

Shares run(double sigma_px) {
  synthetic::Rng rng(400);
  int n = 0, e1 = 0, e2 = 0, p2 = 0;
  double ratio = 0;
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
    ++n;
    e1 += real > b1.total;
    e2 += real > b2.total;
    p2 += real > p.total;
    ratio += real / (p.total / 2);  // against the lambda = 1 scale
  }
  return {100.0 * e1 / n, 100.0 * e2 / n, 100.0 * p2 / n, ratio / n};
}

// Measured: with M_e known exactly (the paper's sec. 4.3 protocol), our implementation of eqs.
// 16-21 underestimates 73-78 % (lambda = 1) and 43-47 % (lambda = 2) of the errors, against the
// paper's 4.5 % and 1 %: the paper's figures are NOT reproduced (see the issue note). The
// prediction from an assumed noise level, which propagates the noise through M^+ to every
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
