// NLL (Ansar & Daniilidis 2003 sec. 2.3): exact on noise-free lines (n = 4 through the second step,
// n >= 5 from the first SVD alone), Line Simulations 1 and 2 (sec. 4.1), and the OI refinement.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <random>

#include "artrack/core/metrics.hpp"
#include "artrack/core/nll.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/synthetic.hpp"
#include "matchers.hpp"

namespace artrack {
namespace {

using testing::PoseNear;

// Measured worst case over these trials: 4e-8 deg (n = 4).
constexpr double kNllExactRad = 1e-7;

TEST(Nll, RecoversTheExactPoseFromNoiseFreeLines) {
  for (int n = 4; n <= 11; ++n) {
    synthetic::Rng rng(80 + n);
    for (int trial = 0; trial < 100; ++trial) {
      const auto problem = synthetic::line_simulation(rng, n, 0.0);
      const PoseResult result = nll(problem.object, problem.image_normalized);
      ASSERT_EQ(result.status, Status::ok) << "n = " << n << ": " << result.message;
      EXPECT_TRUE(
          PoseNear(problem.cam_from_object, result.cam_from_object, kNllExactRad, kNllExactRad))
          << "n = " << n;
      EXPECT_LT(result.residual_rms, 1e-9);
    }
  }
}

struct Errors {
  double nll = 0, refined = 0;
  int failed = 0;
};

Errors line_errors(int n, double sigma, int trials, unsigned seed) {
  synthetic::Rng rng(seed);
  std::vector<double> a, b;
  Errors e;
  for (int trial = 0; trial < trials; ++trial) {
    const auto problem = synthetic::line_simulation(rng, n, sigma);
    const PoseResult linear = solve_lines(Method::nll, problem.object, problem.image_normalized);
    const PoseResult refined =
        solve_lines(Method::nll_oi, problem.object, problem.image_normalized);
    if (!linear.ok() || !refined.ok()) {
      ++e.failed;
      continue;
    }
    a.push_back(
        rotation_error_rad(problem.cam_from_object.rotation, linear.cam_from_object.rotation));
    b.push_back(rotation_error_rad(problem.cam_from_object.rotation,
                                   refined.cam_from_object.rotation));
  }
  // Medians: a linear method's rare far-off answers (n = 4-5 at high noise) would dominate a
  // mean; the benchmark prints both.
  e.nll = testing::median(a);
  e.refined = testing::median(b);
  return e;
}

// Line Simulation 1: six lines, sigma 0.5 to 5 px, 400 poses per level.
TEST(Nll, DegradesGracefullyAndTheRefinementHelpsLineSimulation1) {
  std::vector<double> linear;
  for (double sigma : {0.5, 1.0, 2.0, 3.0, 4.0, 5.0}) {
    const Errors e = line_errors(6, sigma, 400, 90);
    // A linear solution with a point behind the camera, or whose line residual exceeds 20 %
    // of the image lines' spread (it explains nothing: solve_lines reports not_converged), is
    // not counted: measured 3 to 21 of 400, rising with the noise.
    EXPECT_LE(e.failed, 25) << "sigma " << sigma;
    std::printf("sigma %.1f px: %d of 400 not ok\n", sigma, e.failed);
    EXPECT_LT(e.refined, e.nll) << "sigma " << sigma;
    linear.push_back(e.nll);
  }
  for (size_t i = 1; i < linear.size(); ++i) EXPECT_GT(linear[i], linear[i - 1]);
  // About linear in the noise: 10x the noise, at most ~15x the error.
  EXPECT_LT(linear.back() / linear.front(), 15.0);
  EXPECT_LT(linear.back(), 0.1);  // radians, at 5 px
}

// Line Simulation 2: four to eleven lines at 1.5 px.
TEST(Nll, ImprovesWithMoreLinesLineSimulation2) {
  const Errors four = line_errors(4, 1.5, 400, 91);
  const Errors eleven = line_errors(11, 1.5, 400, 92);
  EXPECT_LT(eleven.nll, 0.6 * four.nll);
  EXPECT_LT(eleven.refined, 0.6 * four.refined);
}

TEST(Nll, RejectsDegenerateInput) {
  synthetic::Rng rng(93);
  auto problem = synthetic::line_simulation(rng, 6, 0.0);
  EXPECT_EQ(
      nll(std::span(problem.object).first(3), std::span(problem.image_normalized).first(3)).status,
      Status::too_few);
  EXPECT_EQ(nll(problem.object, std::span(problem.image_normalized).first(5)).status,
            Status::invalid_input);
  auto parallel = problem.object;
  for (auto& line : parallel) line.b = line.a + Vec3(0, 0, 1);
  EXPECT_EQ(nll(parallel, problem.image_normalized).status, Status::degenerate);
  auto coincident = problem.object;
  coincident[2].b = coincident[2].a;
  EXPECT_EQ(nll(coincident, problem.image_normalized).status, Status::degenerate);
  auto nan = problem.image_normalized;
  nan[1].a.x() = kNaN;
  EXPECT_EQ(nll(problem.object, nan).status, Status::invalid_input);
  // Point methods refuse lines and the reverse.
  EXPECT_EQ(solve_lines(Method::posit, problem.object, problem.image_normalized).status,
            Status::invalid_input);
}

}  // namespace
}  // namespace artrack

namespace artrack {
namespace {

// Sec. 3.1: the bound of eq. 15 on the error of NLL's linear solution, from an assumed image
// noise. Line Simulation 1 scenes (sec. 4.1) with six lines, noise 0.5 to 5 px on the segment
// endpoints, 200 trials per level; the share of trials whose real error |x - x~| / |x~|
// exceeds the prediction, for lambda = 1 and 2. (The paper gives no figure for lines; its point
// experiment, sec. 4.3, reports 4.5 % and 1 %.)
// Measured: 36.9 % and 5.2 %, mean real/predicted 0.96 (a first-order RMS-like estimate:
// about a third of the errors exceed it at lambda = 1).
constexpr double kNllUnderestimatedLambda1 = 0.45, kNllUnderestimatedLambda2 = 0.08;
TEST(NllSensitivity, PredictsTheLinearSolutionsErrorOnLineSimulation1) {
  synthetic::Rng rng(4301);
  int under1 = 0, under2 = 0, trials = 0, over_bound = 0;
  double ratio_sum = 0;
  for (double sigma_px : {0.5, 1.0, 2.0, 5.0})
    for (int t = 0; t < 200; ++t) {
      const synthetic::LineProblem p = synthetic::line_simulation(rng, 6, sigma_px);
      const double sigma = sigma_px / p.camera.fx;
      const NllSensitivity s1 = nll_sensitivity(p.object, p.image_normalized, sigma, 1.0);
      if (!s1.ok) continue;
      const auto truth = nll_solution_vector(p.cam_from_object.rotation);
      const double real = (s1.x - truth).norm() / truth.norm();
      ++trials;
      under1 += real > s1.predicted;
      under2 += real > 2 * s1.predicted;
      ratio_sum += real / s1.predicted;
      over_bound += real > s1.bound;  // eq. 15 (lambda 1)
    }
  const double share1 = static_cast<double>(under1) / trials;
  const double share2 = static_cast<double>(under2) / trials;
  std::printf("[ measured ] %d trials: first-order prediction underestimated %.1f %% (lambda 1), "
              "%.1f %% (lambda 2), mean real/predicted %.2f (lambda 1); eq. 15 bound exceeded "
              "%d times\n",
              trials, 100 * share1, 100 * share2, ratio_sum / trials, over_bound);
  EXPECT_EQ(over_bound, 0);
  EXPECT_GE(trials, 780);
  EXPECT_LT(share2, kNllUnderestimatedLambda2);
  EXPECT_LT(share1, kNllUnderestimatedLambda1);
  EXPECT_NEAR(ratio_sum / trials, 1.0, 0.2);
}

}  // namespace
}  // namespace artrack

namespace artrack {
namespace {

// Lines in parallel families (a cube's edges, a tag board's): Ansar & Daniilidis 2003's
// linearization has no unique answer there (Ker(M) of dimension 4 for a cube, measured); NLL takes
// each family's vanishing direction instead, tries the sign choices and keeps the one in front with
// the smallest residual. Exact on noise-free lines; at 0.3 px within kFamilyMeanDeg on average.
TEST(Nll, SolvesLinesInParallelFamiliesFromTheirVanishingDirections) {
  const double h = 0.084;
  const std::vector<Vec3> c = {{0, 0, 0}, {-h, 0, 0}, {-h, h, 0}, {0, h, 0},
                               {0, 0, h}, {-h, 0, h}, {-h, h, h}, {0, h, h}};
  const Pose pose(rotation_from_rodrigues(Vec3(2.100485509, 1.146812236, -0.4560126437)),
                  Vec3(0.02231950571, 0.1071368004, 0.5071128378));  // ViSP's cube, frame 0
  const std::vector<std::vector<std::array<int, 2>>> sets = {
      {{0, 1}, {1, 5}, {5, 6}, {6, 7}, {7, 3}, {3, 0}},                          // outline
      {{0, 1}, {1, 5}, {5, 6}, {6, 7}, {7, 3}, {3, 0}, {0, 4}, {4, 5}, {4, 7}},  // + creases
      {{0, 1}, {1, 2}, {2, 3}, {3, 0}},                                          // one face
  };
  synthetic::Rng rng(77);
  // 0.3 px on the endpoints (fitted edge lines are good to a few tenths of a pixel), 50 trials.
  std::normal_distribution<double> noise(0, 0.3 / 548);
  constexpr double kFamilyMeanDeg = 0.8;  // measured: 0.36 (outline), 0.19 (9), 0.54 deg (a face)
  for (const auto& set : sets) {
    std::vector<ObjectLine> object;
    std::vector<ImageLine> exact;
    for (const auto& [a, b] : set) {
      object.push_back({c[a], c[b]});
      const Vec3 qa = pose * c[a], qb = pose * c[b];
      exact.push_back({qa.head<2>() / qa.z(), qb.head<2>() / qb.z()});
    }
    const PoseResult r = nll(object, exact);
    ASSERT_TRUE(r.ok()) << set.size() << " lines: " << r.message;
    EXPECT_LT(rotation_error_rad(pose.rotation, r.cam_from_object.rotation), kNllExactRad);
    EXPECT_LT((pose.translation - r.cam_from_object.translation).norm(), 1e-9);
    double mean_deg = 0;
    for (int trial = 0; trial < 50; ++trial) {
      std::vector<ImageLine> noisy = exact;
      for (auto& l : noisy) {
        l.a += Vec2(noise(rng), noise(rng));
        l.b += Vec2(noise(rng), noise(rng));
      }
      const PoseResult linear = nll(object, noisy);
      ASSERT_TRUE(linear.ok()) << linear.message;
      const PoseResult n = nll_refine(object, noisy, linear.cam_from_object);
      mean_deg += rotation_error_rad(pose.rotation, n.cam_from_object.rotation) * 180 / M_PI / 50;
    }
    std::printf("[ measured ] %zu lines in families at 0.3 px: mean %.2f deg after OI\n",
                set.size(), mean_deg);
    EXPECT_LT(mean_deg, kFamilyMeanDeg);
  }
}

}  // namespace
}  // namespace artrack
