// Correspondence by minimum POS deformation (DeMenthon & Davis 1995 sec. 12 and 17): shuffled image
// points plus spurious ones at 1 px noise, with and without a prior pose.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include "artrack/core/correspondence.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/synthetic.hpp"
#include "matchers.hpp"

namespace artrack {
namespace {

struct Trial {
  std::vector<Vec3> object;
  std::vector<Vec2> shuffled;
  std::vector<int> truth;  // image index of each model point
  Pose cam_from_object;
};

// n random points in a 10 cm cube at 60-150 cm (f = 760), 1 px Gaussian noise, `extra`
// spurious points spread over the view, all shuffled.
Trial make_trial(synthetic::Rng& rng, int n, int extra, int k) {
  auto p = synthetic::object_scene(rng, n, 6 + k % 10, 0);
  Trial t;
  t.object = p.object;
  t.cam_from_object = p.cam_from_object;
  std::vector<Vec2> image;
  for (const Vec3& x : p.object) {
    const Vec2 px =
        p.camera.project(p.cam_from_object * x) +
        Vec2(synthetic::clipped_gaussian(rng, 1.0), synthetic::clipped_gaussian(rng, 1.0));
    image.push_back(p.camera.normalized_from_pixel(px));
  }
  std::uniform_real_distribution<double> u(-0.25, 0.25);
  for (int e = 0; e < extra; ++e) image.emplace_back(u(rng), u(rng));
  std::vector<int> perm(image.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  t.shuffled.resize(image.size());
  for (size_t i = 0; i < image.size(); ++i) t.shuffled[perm[i]] = image[i];
  t.truth.assign(perm.begin(), perm.begin() + n);
  return t;
}

int right_assignments(int n, int extra, bool prior, unsigned seed, int trials) {
  synthetic::Rng rng(seed);
  int right = 0;
  for (int k = 0; k < trials; ++k) {
    const Trial t = make_trial(rng, n, extra, k);
    MatchOptions options;
    // The previous frame's pose: a couple of degrees and millimetres away.
    Pose previous = t.cam_from_object;
    previous.rotation = rotation_from_rodrigues(Vec3(0.03, -0.02, 0.02)) * previous.rotation;
    previous.translation += Vec3(0.3, -0.2, 0.5);
    if (prior) options.prior = &previous;
    const MatchResult r = match_points(t.object, t.shuffled, options);
    right += r.pose.ok() && r.assignment == t.truth;
  }
  return right;
}

// Four-point POSIT (BasisPosit, the bases of the search and of the tracker's acquisition), on
// exact projections of four points spanning a volume (a twentieth of their legs' box at least,
// as the acquisition's junctions) at 10-20 times their size: G is near zero (below kExactG)
// and the pose within kPoseShare of the distance (its eight perspective iterations); with two
// image points swapped G is large (above kWrongG) in nearly all views; coplanar points are
// refused. Measured: worst G 0.0004 and pose error 0.02 % exact; swapped, 7 of 200 below 0.3.
TEST(Correspondence, FourPointPositGivesThePoseAndTheDeformationOfABasis) {
  constexpr double kExactG = 0.02, kWrongG = 0.3, kPoseShare = 0.01;
  synthetic::Rng rng(11);
  int tried = 0, wrong_low = 0;
  double worst_g = 0, worst_share = 0;
  for (int k = 0; tried < 200 && k < 5000; ++k) {
    const auto p = synthetic::object_scene(rng, 4, 10 + k % 11, 0);
    const Vec3 a = p.object[1] - p.object[0], b = p.object[2] - p.object[0], c = p.object[3] - p.object[0];
    if (std::abs(a.cross(b).dot(c)) < 0.05 * a.norm() * b.norm() * c.norm()) continue;
    ++tried;
    const BasisPosit basis({p.object[0], p.object[1], p.object[2], p.object[3]});
    ASSERT_TRUE(basis.valid());
    std::array<Vec2, 4> image;
    for (int i = 0; i < 4; ++i) {
      const Vec3 q = p.cam_from_object * p.object[i];
      image[i] = q.head<2>() / q.z();
    }
    Pose pose;
    worst_g = std::max(worst_g, basis.solve(image, &pose));
    worst_share = std::max(worst_share, (pose.translation - p.cam_from_object.translation).norm() /
                                            p.cam_from_object.translation.norm());
    std::swap(image[1], image[2]);
    wrong_low += !(basis.solve(image, &pose) > kWrongG);
  }
  std::printf("[ measured ] %d bases: worst G %.4f, pose %.4f of the distance; swapped below "
              "%.2f: %d\n", tried, worst_g, worst_share, kWrongG, wrong_low);
  EXPECT_EQ(tried, 200);
  EXPECT_LT(worst_g, kExactG);
  EXPECT_LT(worst_share, kPoseShare);
  EXPECT_LE(wrong_low, 10);
  const BasisPosit flat({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0)});
  EXPECT_FALSE(flat.valid());
  Pose pose;
  EXPECT_FALSE(std::isfinite(flat.solve({Vec2(0, 0), Vec2(1, 0), Vec2(0, 1), Vec2(1, 1)}, &pose)));
}

// Measured (100 trials each): 94-97 % without a prior and no spurious points, 77-91 % with 3
// spurious points; 93-98 % with a prior. Misses are mostly swaps of two model points whose
// images lie a pixel or two apart.
TEST(Correspondence, FindsTheAssignmentOfShuffledPointsAmongSpuriousOnes) {
  EXPECT_GE(right_assignments(6, 0, false, 101, 100), 90);
  EXPECT_GE(right_assignments(7, 3, false, 102, 100), 75);
  EXPECT_GE(right_assignments(9, 0, false, 103, 100), 88);
}

TEST(Correspondence, APriorPoseGatesTheSearchAndResolvesSymmetry) {
  EXPECT_GE(right_assignments(7, 3, true, 104, 100), 88);
  // The cube's 8 corners are symmetric: without a prior the right assignment is one of 48
  // equivalent ones; with the previous frame's pose it is found.
  EXPECT_GE(right_assignments(8, 3, true, 105, 100), 85);
}

TEST(Correspondence, ReportsWhatItCannotDo) {
  const std::vector<Vec3> line{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}, {4, 0, 0}};
  const std::vector<Vec2> image{{0, 0}, {0.1, 0}, {0.1, 0.1}, {0, 0.1}, {0.05, 0.05}};
  EXPECT_EQ(match_points(line, image).pose.status, Status::degenerate);
  // A square with its centre, seen face on: matched (the planar search), and its symmetric
  // readings reported, since the image cannot tell which corner is which.
  const std::vector<Vec3> square{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, 0}};
  std::vector<Vec2> seen;
  for (const Vec3& p : square) seen.emplace_back((p.x() - 0.5) * 0.1, (p.y() - 0.5) * 0.1);
  const MatchResult m = match_points(square, seen);
  EXPECT_TRUE(m.pose.ok());
  EXPECT_TRUE(m.ambiguous);
  synthetic::Rng rng(106);
  const Trial t = make_trial(rng, 6, 0, 0);
  EXPECT_EQ(match_points(t.object, std::span(t.shuffled).first(5)).pose.status, Status::too_few);
}

}  // namespace
}  // namespace artrack

namespace artrack {
namespace {

// The search itself (no prior): 5-8 model points in a 10 cm box at 0.3-0.6 m (f = 800), 1-3
// spurious points inside the object's image, noise up to 1 px. The assignment returned must
// be the true one or fit the image at least as well, in at least 99 % of seeded problems, and
// a pose must come back whenever the true assignment fits (the test prints its count). The
// misses are n = 5-8 with spurious points where a wrong assignment explains the image nearly
// as well.
constexpr int kSearchTrials = 1000;
constexpr double kMinNotWorseShare = 0.99;

TEST(Correspondence, TheSearchFindsAnAssignmentAtLeastAsGoodAsTheTrueOne) {
  synthetic::Rng rng(91);
  std::uniform_int_distribution<int> model_points(5, 8), spurious(1, 3);
  std::uniform_real_distribution<double> noise(0.0, 1.0), in_box(-0.05, 0.05),
      depth(0.3, 0.6), unit(0.0, 1.0);
  Camera camera;
  camera.fx = camera.fy = 800;
  camera.cx = 320;
  camera.cy = 240;
  int not_worse = 0, without_pose = 0;
  for (int trial = 0; trial < kSearchTrials; ++trial) {
    const int n = model_points(rng), s = spurious(rng);
    const double sigma = noise(rng);
    std::normal_distribution<double> jitter(0.0, sigma > 0 ? sigma : 1e-12);
    std::vector<Vec3> object;
    for (int i = 0; i < n; ++i) object.emplace_back(in_box(rng), in_box(rng), in_box(rng));
    const Pose truth(synthetic::random_rotation(rng),
                     Vec3(in_box(rng), in_box(rng), depth(rng)));
    std::vector<Vec2> true_px;
    Vec2 lo = Vec2::Constant(1e9), hi = Vec2::Constant(-1e9);
    for (const Vec3& x : object) {
      true_px.push_back(camera.project(truth * x) + Vec2(jitter(rng), jitter(rng)));
      lo = lo.cwiseMin(true_px.back());
      hi = hi.cwiseMax(true_px.back());
    }
    std::vector<Vec2> px = true_px;
    for (int k = 0; k < s; ++k)
      px.emplace_back(lo.x() + unit(rng) * (hi.x() - lo.x()), lo.y() + unit(rng) * (hi.y() - lo.y()));
    std::vector<int> order(px.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<Vec2> image(px.size());
    std::vector<int> true_assignment(n);
    for (size_t j = 0; j < order.size(); ++j) {
      image[j] = camera.normalized_from_pixel(px[order[j]]);
      if (order[j] < n) true_assignment[order[j]] = static_cast<int>(j);
    }
    std::vector<Vec2> true_image;
    for (const Vec2& p : true_px) true_image.push_back(camera.normalized_from_pixel(p));
    const PoseResult reference = solve(Method::automatic, object, true_image);
    const MatchResult m = match_points(object, image);
    if (!m.pose.ok()) {
      without_pose += reference.ok();
      continue;
    }
    not_worse += m.assignment == true_assignment ||
                 m.pose.residual_rms <= reference.residual_rms * (1 + 1e-4);
  }
  std::printf("[ measured ] %d of %d at least as good as the true assignment, %d without a pose\n",
              not_worse, kSearchTrials, without_pose);
  EXPECT_GE(not_worse, kMinNotWorseShare * kSearchTrials);
  EXPECT_EQ(without_pose, 0);
}

}  // namespace
}  // namespace artrack
