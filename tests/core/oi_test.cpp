// Orthogonal Iteration (Lu, Hager & Mjolsness 2000): convergence from the weak-perspective start
// (sec. 3.4), global convergence from random starts (sec. 3.3, 4.1), monotone objective (eq. 32),
// and the depth weighting of sec. 3.5 (eq. 46).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "artrack/core/metrics.hpp"
#include "artrack/core/oi.hpp"
#include "artrack/core/planar.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/synthetic.hpp"
#include "matchers.hpp"

namespace artrack {
namespace {

using testing::PoseNear;

// Lu, Hager & Mjolsness 2000 sec. 4.1 (test D1): the corners of [-5, 5]^3, t = (5, 5, tz) with tz /
// 10 from
// 1.5 to 50, uniformly random rotations, Gaussian noise at SNR = 70 dB, i.e.
// sigma = 10^(-70/20) * 10 / tz in normalized units.
struct LuProblem {
  Pose truth;
  std::vector<Vec3> object;
  std::vector<Vec2> image;
};

LuProblem lu_problem(synthetic::Rng& rng, double tz) {
  LuProblem p;
  for (int i = 0; i < 8; ++i) p.object.emplace_back(i & 1 ? 5 : -5, i & 2 ? 5 : -5, i & 4 ? 5 : -5);
  p.truth = Pose(synthetic::random_rotation(rng), Vec3(5, 5, tz));
  std::normal_distribution<double> noise(0, std::pow(10.0, -70.0 / 20.0) * 10.0 / tz);
  for (const Vec3& x : p.object) {
    const Vec3 q = p.truth * x;
    p.image.push_back(q.head<2>() / q.z() + Vec2(noise(rng), noise(rng)));
  }
  return p;
}

TEST(Oi, ConvergesInFiveToTenIterationsFromTheWeakPerspectiveStart) {
  // Counted as the iterations until the objective is within 1 % of its converged value: the
  // stopping rule then adds a few iterations that change the pose below the noise.
  synthetic::Rng rng(41);
  std::vector<double> to_converge;
  double history[256];
  for (double tz10 = 1.5; tz10 <= 50; tz10 += 1)
    for (int trial = 0; trial < 20; ++trial) {
      const LuProblem p = lu_problem(rng, tz10 * 10);
      OiOptions options;
      options.weighting = OiWeighting::none;  // the paper's algorithm
      options.relative_tolerance = 1e-9;
      options.history = history;
      options.history_capacity = 256;
      const PoseResult result = oi(p.object, p.image, options);
      ASSERT_EQ(result.status, Status::ok) << result.message;
      EXPECT_TRUE(PoseNear(p.truth, result.cam_from_object, 0.01, 0.01));
      int k = 0;
      while (k < result.iterations && history[k] > 1.01 * result.objective) ++k;
      to_converge.push_back(k);
    }
  EXPECT_LE(testing::median(to_converge), 10.0);
  EXPECT_GE(testing::median(to_converge), 5.0);
}

TEST(Oi, ReachesTheTruePoseFromRandomStartsThatKeepTheObjectInFront) {
  // Sec. 3.3 and 4.1: "the only constraint on R(0) for OI to recover the true pose is that it
  // does not place the object behind the camera".
  synthetic::Rng rng(42);
  int reached = 0, trials = 0;
  for (double tz10 = 1.5; tz10 <= 50; tz10 += 2)
    for (int trial = 0; trial < 20; ++trial) {
      const LuProblem p = lu_problem(rng, tz10 * 10);
      Mat3 start;
      do {
        start = synthetic::random_rotation(rng);
      } while (!all_in_front(Pose(start, oi_translation(p.object, p.image, start)), p.object));
      OiOptions options;
      options.weighting = OiWeighting::none;
      options.relative_tolerance = 1e-9;
      options.max_iterations = 500;
      const PoseResult result = oi_refine(p.object, p.image, Pose(start, Vec3::Zero()), options);
      ++trials;
      reached += PoseNear(p.truth, result.cam_from_object, 1e-3, 1e-3) ? 1 : 0;
    }
  EXPECT_EQ(reached, trials);  // measured: 2450 of 2450 with a wider sweep
}

TEST(Oi, ObjectiveNeverIncreases) {
  // Eq. 32: E(R(k+1)) <= E(R(k)) for the unweighted objective, from any start.
  synthetic::Rng rng(43);
  double history[512];
  for (int trial = 0; trial < 300; ++trial) {
    const auto problem = trial % 2 ? synthetic::point_simulation(rng, 6, 2.0)
                                   : synthetic::object_scene(rng, 8, 4 + trial % 30, 2);
    OiOptions options;
    options.weighting = OiWeighting::none;
    options.relative_tolerance = 1e-12;
    options.max_iterations = 400;
    options.history = history;
    options.history_capacity = 512;
    const Pose start(synthetic::random_rotation(rng), Vec3::Zero());
    const PoseResult result = oi_refine(problem.object, problem.image_normalized, start, options);
    for (int k = 1; k <= result.iterations; ++k)
      EXPECT_LE(history[k], history[k - 1] * (1 + 1e-12) + 1e-300) << "iteration " << k;
  }
}

TEST(Oi, DepthWeightsBeatTheUnweightedObjectiveOnWideFieldNoisyData) {
  // Sec. 3.5: the object-space error leans towards far points; with depths from 20 to 200 and
  // isotropic pixel noise, the weights of eq. 46 give the more accurate pose (on average).
  synthetic::Rng rng(44);
  std::vector<double> weighted, plain;
  for (int trial = 0; trial < 500; ++trial) {
    const auto problem = synthetic::point_simulation(rng, 8, 1.5);
    SolveOptions options;
    options.oi.weighting = OiWeighting::depth;
    const auto a = solve(Method::npl_oi, problem.object, problem.image_normalized, options);
    options.oi.weighting = OiWeighting::none;
    const auto b = solve(Method::npl_oi, problem.object, problem.image_normalized, options);
    ASSERT_TRUE(a.ok() && b.ok());
    weighted.push_back(
        rotation_error_rad(problem.cam_from_object.rotation, a.cam_from_object.rotation));
    plain.push_back(
        rotation_error_rad(problem.cam_from_object.rotation, b.cam_from_object.rotation));
  }
  EXPECT_LT(testing::mean(weighted), 0.9 * testing::mean(plain));  // measured ~0.83
  EXPECT_EQ(OiOptions{}.weighting, OiWeighting::depth);            // and it is the default
}

TEST(Oi, IsExactOnNoiseFreeData) {
  synthetic::Rng rng(45);
  for (int trial = 0; trial < 100; ++trial) {
    const LuProblem p = lu_problem(rng, 60);
    std::vector<Vec2> exact;
    for (const Vec3& x : p.object) {
      const Vec3 q = p.truth * x;
      exact.push_back(q.head<2>() / q.z());
    }
    OiOptions options;
    options.relative_tolerance = 0;
    options.absolute_tolerance = 1e-28;
    options.max_iterations = 300;
    const PoseResult result = oi(p.object, exact, options);
    EXPECT_TRUE(PoseNear(p.truth, result.cam_from_object, 1e-7, 1e-7));
  }
}

}  // namespace
}  // namespace artrack

namespace artrack {
namespace {

// A planar target seen from NPL's start (about 8 degrees off on a tag's four corners): plain OI
// (Lu, Hager & Mjolsness 2000 as written) crawls along the flat valley between the two minima of
// the planar ambiguity, and its objective rule either hits the iteration cap or stops degrees
// short. With the acceleration for planar targets (OiOptions::accelerate) npl+oi must reach the
// minimum the planar solver's refinement finds, say ok, and take a few tens of iterations at most.
constexpr double kSameMinimumDeg = 0.01;  // at 0.02 px; measured worst 0.004 (Python harness)
constexpr int kMaxPlanarIterations = 60;  // measured: median 3 noise-free, 25 at 0.02 px, max 42

struct PlanarRun {
  int not_ok = 0, max_iterations = 0;
  double worst_deg = 0;
};

PlanarRun npl_oi_on_tags(double noise_px, bool accelerate) {
  synthetic::Rng rng(61);
  std::uniform_real_distribution<double> distance(0.3, 1.0);
  PlanarRun run;
  for (int trial = 0; trial < 200; ++trial) {
    const auto problem =
        synthetic::planar_scene(rng, synthetic::tag_corners(0.05), distance(rng), 1.0, noise_px);
    SolveOptions options;
    options.oi.accelerate = accelerate;
    const PoseResult r = solve(Method::npl_oi, problem.object, problem.image_normalized, options);
    PlanarOptions reference;
    reference.refine_with_oi = true;
    reference.refine_reprojection = false;  // OI's own minimum, which npl+oi must reach
    reference.oi.relative_tolerance = 1e-12;
    reference.oi.max_iterations = 5000;
    const PoseResult p = planar_pose(problem.object, problem.image_normalized, reference);
    run.not_ok += !r.ok();
    run.max_iterations = std::max(run.max_iterations, r.iterations);
    double d = rotation_error_rad(p.cam_from_object.rotation, r.cam_from_object.rotation);
    for (const PoseResult& a : p.alternatives)
      d = std::min(d, rotation_error_rad(a.cam_from_object.rotation, r.cam_from_object.rotation));
    run.worst_deg = std::max(run.worst_deg, d * 180 / M_PI);
  }
  std::printf("[ measured ] %.2f px, accelerate %d: %d not ok, at most %d iterations, worst %.4f "
              "deg from the planar minimum\n",
              noise_px, accelerate, run.not_ok, run.max_iterations, run.worst_deg);
  return run;
}

TEST(Oi, PlanarTargetsReachThePlanarMinimumFromNplsStart) {
  for (double noise : {0.0, 0.02}) {
    const PlanarRun run = npl_oi_on_tags(noise, true);
    EXPECT_EQ(run.not_ok, 0) << noise;
    EXPECT_LE(run.max_iterations, kMaxPlanarIterations) << noise;
    EXPECT_LT(run.worst_deg, kSameMinimumDeg) << noise;
  }
  // Plain OI on the same problems: what the acceleration is for.
  const PlanarRun plain = npl_oi_on_tags(0.02, false);
  EXPECT_GT(plain.not_ok + (plain.worst_deg > 1.0 ? 1 : 0), 0);
}

}  // namespace
}  // namespace artrack
