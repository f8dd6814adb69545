// Correspondence by minimum POS deformation (paper 002 sec. 12 and 17): shuffled image points
// plus spurious ones at 1 px noise, with and without a prior pose.
#include <gtest/gtest.h>

#include <numeric>

#include "artrack/core/correspondence.hpp"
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
  const std::vector<Vec3> square{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, 0}};
  const std::vector<Vec2> image{{0, 0}, {0.1, 0}, {0.1, 0.1}, {0, 0.1}, {0.05, 0.05}};
  EXPECT_EQ(match_points(square, image).pose.status, Status::degenerate);
  synthetic::Rng rng(106);
  const Trial t = make_trial(rng, 6, 0, 0);
  EXPECT_EQ(match_points(t.object, std::span(t.shuffled).first(5)).pose.status, Status::too_few);
}

}  // namespace
}  // namespace artrack
