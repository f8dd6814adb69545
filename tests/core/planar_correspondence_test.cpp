// Correspondence for coplanar model points (correspondence.hpp: BasisPlanar, match_points on a
// flat model): DeMenthon & Davis 1995 sec. 12's deformation on a homography basis, among
// spurious points spread over the whole view, with and without a prior, and the readings a
// symmetric flat target leaves open reported rather than guessed.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include "artrack/core/correspondence.hpp"
#include "artrack/core/metrics.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/symmetry.hpp"
#include "artrack/core/synthetic.hpp"

namespace artrack {
namespace {

constexpr double kFocal = 800, kWidth = 640, kHeight = 480;

Camera camera640() {
  Camera c;
  c.fx = c.fy = kFocal;
  c.cx = kWidth / 2;
  c.cy = kHeight / 2;
  return c;
}

// n points on a plate of 12 x 9 cm at random, at least 1.5 cm apart (dots do not overlap).
std::vector<Vec3> random_plate(synthetic::Rng& rng, int n) {
  std::uniform_real_distribution<double> x(-0.06, 0.06), y(-0.045, 0.045);
  std::vector<Vec3> out;
  while (static_cast<int>(out.size()) < n) {
    const Vec3 p(x(rng), y(rng), 0);
    bool apart = true;
    for (const Vec3& q : out) apart &= (p - q).norm() > 0.015;
    if (apart) out.push_back(p);
  }
  return out;
}

// A view of the plate from its +z side: 0.25-0.8 m away, tilted up to 60 degrees, anywhere in
// the image with every point inside it.
bool random_view(synthetic::Rng& rng, const std::vector<Vec3>& plate, Pose* pose) {
  std::uniform_real_distribution<double> distance(0.25, 0.8), tilt(0, 60 * M_PI / 180),
      angle(-M_PI, M_PI), shift(-0.35, 0.35);
  const Camera camera = camera640();
  for (int attempt = 0; attempt < 100; ++attempt) {
    const double d = distance(rng), t = tilt(rng), a = angle(rng);
    const Vec3 eye(d * std::sin(t) * std::cos(a), d * std::sin(t) * std::sin(a), d * std::cos(t));
    Pose p = synthetic::look_at(eye, Vec3::Zero());
    const Mat3 roll = rotation_from_rodrigues(Vec3(0, 0, angle(rng)));
    p.rotation = roll * p.rotation;
    p.translation = roll * p.translation;
    p.translation.x() += shift(rng) * d;
    p.translation.y() += shift(rng) * d * 0.75;
    bool inside = true;
    for (const Vec3& x : plate) {
      const Vec3 q = p * x;
      const Vec2 px = camera.project(q);
      inside &= q.z() > 0 && px.x() > 5 && px.x() < kWidth - 5 && px.y() > 5 && px.y() < kHeight - 5;
    }
    if (inside) {
      *pose = p;
      return true;
    }
  }
  return false;
}

struct FlatTrial {
  std::vector<Vec3> object;
  std::vector<Vec2> image;  // normalized, shuffled
  std::vector<int> truth;   // image index of each model point
  Pose cam_from_object;
};

FlatTrial make_flat_trial(synthetic::Rng& rng, const std::vector<Vec3>& plate, int spurious,
                          double sigma_px) {
  const Camera camera = camera640();
  FlatTrial t;
  t.object = plate;
  while (!random_view(rng, plate, &t.cam_from_object)) {
  }
  std::vector<Vec2> px;
  for (const Vec3& x : plate)
    px.push_back(camera.project(t.cam_from_object * x) +
                 Vec2(synthetic::clipped_gaussian(rng, sigma_px),
                      synthetic::clipped_gaussian(rng, sigma_px)));
  std::uniform_real_distribution<double> u(0, kWidth), v(0, kHeight);
  while (static_cast<int>(px.size()) < static_cast<int>(plate.size()) + spurious) {
    const Vec2 p(u(rng), v(rng));
    // Spurious spots are other spots: not on top of the target's own.
    bool apart = true;
    for (size_t i = 0; i < plate.size(); ++i) apart &= (p - px[i]).norm() > 3;
    if (apart) px.push_back(p);
  }
  std::vector<int> order(px.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  t.image.resize(px.size());
  t.truth.resize(plate.size());
  for (size_t j = 0; j < order.size(); ++j) {
    t.image[j] = camera.normalized_from_pixel(px[order[j]]);
    if (order[j] < static_cast<int>(plate.size())) t.truth[order[j]] = static_cast<int>(j);
  }
  return t;
}

// Exact views of four plate points: G below kExactG and the pose within kPoseShare of the
// distance; with two image points swapped, G above kWrongG in nearly every view; four points
// not on one plane are refused.
TEST(PlanarCorrespondence, HomographyBasisGivesThePoseAndTheDeformation) {
  constexpr double kExactG = 1e-6, kWrongG = 0.3, kPoseShare = 1e-6;
  constexpr int kTrials = 300;
  synthetic::Rng rng(3101);
  const Camera camera = camera640();
  int wrong_low = 0;
  double worst_g = 0, worst_share = 0;
  for (int k = 0; k < kTrials; ++k) {
    const std::vector<Vec3> plate = random_plate(rng, 4);
    const BasisPlanar basis({plate[0], plate[1], plate[2], plate[3]});
    ASSERT_TRUE(basis.valid());
    Pose truth;
    ASSERT_TRUE(random_view(rng, plate, &truth));
    std::array<Vec2, 4> image;
    for (int i = 0; i < 4; ++i) image[i] = camera.normalized_from_pixel(camera.project(truth * plate[i]));
    Pose pose;
    worst_g = std::max(worst_g, basis.solve(image, &pose));
    worst_share = std::max(worst_share, (pose.translation - truth.translation).norm() /
                                            truth.translation.norm());
    std::swap(image[1], image[2]);
    wrong_low += !(basis.solve(image, &pose) > kWrongG);
  }
  std::printf("[ figures  ] %d bases: worst G %.2g, pose %.2g of the distance; swapped below "
              "%.1f: %d\n", kTrials, worst_g, worst_share, kWrongG, wrong_low);
  EXPECT_LT(worst_g, kExactG);
  EXPECT_LT(worst_share, kPoseShare);
  EXPECT_LE(wrong_low, kTrials / 10);
  const BasisPlanar solid({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)});
  EXPECT_FALSE(solid.valid());
  const BasisPlanar line({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3(0, 1, 0)});
  EXPECT_FALSE(line.valid());
}

// A pose within this (mean image distance of the target's points from their true
// projections) is right; beyond it, wrong.
constexpr double kRightPx = 2;

struct SearchFigures {
  int trials = 0, right = 0, not_worse = 0, without_pose = 0, exhausted = 0;
  // Readings reported unambiguous (no rival, not chance by the false-alarm count): right ones,
  // and wrong ones (the goal is none).
  int right_certain = 0, wrong_certain = 0;
  double worst_ms = 0;
};

// Prior-free search on asymmetric random plates of n points among `spurious` points spread over
// the whole 640 x 480 view (the target's own spots kept apart from them), sigma_px noise.
SearchFigures search_plates(unsigned seed, int trials, int n_lo, int n_hi, int spurious_lo,
                            int spurious_hi, double sigma_px, double budget_ms,
                            long max_bases = 2'000'000) {
  synthetic::Rng rng(seed);
  std::uniform_int_distribution<int> points(n_lo, n_hi), extra(spurious_lo, spurious_hi);
  SearchFigures f;
  for (int k = 0; k < trials; ++k) {
    const std::vector<Vec3> plate = random_plate(rng, points(rng));
    const FlatTrial t = make_flat_trial(rng, plate, extra(rng), sigma_px);
    MatchOptions options;
    options.budget_ms = budget_ms;
    options.max_bases = max_bases;
    options.noise = std::max(sigma_px, 0.3) / kFocal;
    const auto t0 = std::chrono::steady_clock::now();
    const MatchResult m = match_points(t.object, t.image, options);
    f.worst_ms = std::max(
        f.worst_ms,
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    ++f.trials;
    f.exhausted += m.exhausted;
    if (!m.pose.ok()) {
      ++f.without_pose;
      continue;
    }
    std::vector<Vec2> true_image;
    for (int j : t.truth) true_image.push_back(t.image[j]);
    const PoseResult reference = solve(Method::planar_oi, t.object, true_image);
    f.right += m.assignment == t.truth;
    // Right and wrong by where the pose puts the target: its points' mean image distance
    // from their true projections.
    const Camera camera = camera640();
    double error_px = 0;
    for (const Vec3& x : t.object)
      error_px += (camera.project(m.pose.cam_from_object * x) -
                   camera.project(t.cam_from_object * x)).norm() /
                  static_cast<double>(t.object.size());
    f.right_certain += !m.ambiguous && error_px <= kRightPx;
    f.wrong_certain += !m.ambiguous && error_px > kRightPx;
    f.not_worse += m.assignment == t.truth ||
                   (reference.ok() && m.pose.residual_rms <= reference.residual_rms * (1 + 1e-4));
  }
  std::printf("[ figures  ] seed %u: %d plates of %d-%d points among %d-%d spurious, %.1f px: "
              "%d right, %d at least as good, %d without a pose (%d out of budget); unambiguous: %d "
              "right, %d wrong; worst %.1f ms\n",
              seed, f.trials, n_lo, n_hi, spurious_lo, spurious_hi, sigma_px, f.right,
              f.not_worse, f.without_pose, f.exhausted, f.right_certain, f.wrong_certain,
              f.worst_ms);
  return f;
}

// Few spurious points: the right assignment (or one that fits at least as well) in
// kMinNotWorse of the plates, and no wrong pose reported unambiguous. Among 80-100 spurious
// points spread over the view, five to eight dots are found within the budget less often
// (kMinNotWorseCluttered), chance readings fit as well as the truth, and the false-alarm count
// calls most of them ambiguous; a few wrong poses still pass as unambiguous
// (kMaxWrongCertainCluttered: the limit this search has, stated in BENCHMARKS.md, "Rendered dot targets"). Seeds 3201 and
// 3202 were used in development; 3204 and 3205 are checked the same way.
constexpr double kMinNotWorse = 0.97, kMinNotWorseCluttered = 0.75;
constexpr double kMaxWrongCertainCluttered = 0.05;
constexpr double kBudgetMs = 30;
// The confirmation after the budget, and timer checks. Under a sanitizer (several times slower,
// and CI runs it beside other tests on two cores) the wall clock also counts the waits of a
// preempted thread: the bound there is twice the budget.
#if defined(__SANITIZE_ADDRESS__)
constexpr double kBudgetSlackMs = 30;
#else
constexpr double kBudgetSlackMs = 8;
#endif

// What the search finds is checked with its size bounded by a count of bases (about what 30 ms
// allows on a quiet two-core machine), so that a loaded machine does not change it; that the
// budget in milliseconds holds is checked apart, on the cluttered plates.
constexpr long kBasesLikeTheBudget = 60'000;

TEST(PlanarCorrespondence, FindsFlatTargetsWithoutAPriorAmongAHundredSpuriousPoints) {
  for (unsigned seed : {3201u, 3204u}) {
    const SearchFigures few = search_plates(seed, 100, 4, 12, 0, 5, 0.5, 0, kBasesLikeTheBudget);
    EXPECT_GE(few.not_worse, kMinNotWorse * few.trials) << "seed " << seed;
    EXPECT_EQ(few.wrong_certain, 0) << "seed " << seed;
    const SearchFigures many =
        search_plates(seed + 1, 60, 5, 8, 80, 100, 0.5, 0, kBasesLikeTheBudget);
    EXPECT_GE(many.not_worse, kMinNotWorseCluttered * many.trials) << "seed " << seed + 1;
    EXPECT_LE(many.wrong_certain, kMaxWrongCertainCluttered * many.trials) << "seed " << seed + 1;
  }
}

// The budget is wall-clock: the search stops on it, and only the confirmation of what it found
// comes after (kBudgetSlackMs).
TEST(PlanarCorrespondence, TheSearchKeepsItsBudget) {
  const SearchFigures f = search_plates(3206, 20, 5, 8, 80, 100, 0.5, kBudgetMs);
  EXPECT_LT(f.worst_ms, kBudgetMs + kBudgetSlackMs);
}

// With the previous frame's pose (2 degrees and a few millimetres off) the gates keep the
// search small and the right assignment comes back in every trial.
TEST(PlanarCorrespondence, APriorGatesTheSearch) {
  synthetic::Rng rng(3301);
  int right = 0;
  constexpr int kTrials = 100;
  for (int k = 0; k < kTrials; ++k) {
    const FlatTrial t = make_flat_trial(rng, random_plate(rng, 6), 100, 0.5);
    Pose previous = t.cam_from_object;  // turned about the plate's centre, and moved
    previous.rotation = previous.rotation * rotation_from_rodrigues(Vec3(0.01, -0.01, 0.01));
    previous.translation += Vec3(0.002, -0.001, 0.003);
    MatchOptions options;
    options.prior = &previous;
    options.gate = 14 / kFocal;
    options.noise = 0.5 / kFocal;
    const MatchResult m = match_points(t.object, t.image, options);
    right += m.pose.ok() && m.assignment == t.truth;
  }
  EXPECT_GE(right, kTrials - 1);
}

// A rectangle of four dots with one at its centre (as ViSP's mire target) has a half-turn
// symmetry: without a prior the image cannot say which corner is which, and the search says so
// (ambiguous, the turned reading among the rivals); with a prior it takes the reading closest
// to it. Told which side the dots face, the mirrored readings from behind are not offered.
TEST(PlanarCorrespondence, ASymmetricTargetIsReportedAmbiguousAndThePriorDecides) {
  const std::vector<Vec3> mire{{-0.05, -0.0405, 0}, {0.05, -0.0405, 0}, {0.05, 0.0405, 0},
                               {-0.05, 0.0405, 0},  {0, 0, 0}};
  const Vec3 facing(0, 0, 1);
  synthetic::Rng rng(3401);
  int ambiguous = 0, turned_rival = 0, prior_right = 0;
  constexpr int kTrials = 50;
  for (int k = 0; k < kTrials; ++k) {
    const FlatTrial t = make_flat_trial(rng, mire, 20, 0.3);
    MatchOptions options;
    options.noise = 0.3 / kFocal;
    options.facing = &facing;
    const MatchResult free = match_points(t.object, t.image, options);
    ASSERT_TRUE(free.pose.ok()) << k;
    ambiguous += free.ambiguous;
    const std::vector<int> turned{t.truth[2], t.truth[3], t.truth[0], t.truth[1], t.truth[4]};
    bool has_turned = free.assignment == turned;
    for (const MatchRival& r : free.rivals) has_turned |= r.assignment == turned;
    turned_rival += has_turned && (free.assignment == t.truth || free.assignment == turned);
    options.prior = &t.cam_from_object;
    options.gate = 14 / kFocal;
    const MatchResult tracked = match_points(t.object, t.image, options);
    prior_right += tracked.pose.ok() && tracked.assignment == t.truth;
  }
  EXPECT_EQ(ambiguous, kTrials);
  EXPECT_EQ(turned_rival, kTrials);
  EXPECT_EQ(prior_right, kTrials);
}

// A die's face (12 pips around the border of a 4 x 4 grid, ViSP's die: data/README.md) looks
// the same turned by a quarter turn. Declared, those turns make the turned readings one answer:
// the reading is decided and is a symmetric image of the truth. Declared only in part (the
// half turn), the quarter-turned readings no declared symmetry relates stay rivals; undeclared,
// every turned reading does.
TEST(PlanarCorrespondence, DeclaredSymmetriesMakeSymmetricReadingsOneAnswer) {
  std::vector<Vec3> face;
  const std::array<std::pair<int, int>, 12> ring{{{0, 0}, {1, 0}, {2, 0}, {3, 0}, {3, 1}, {3, 2},
                                                  {3, 3}, {2, 3}, {1, 3}, {0, 3}, {0, 2}, {0, 1}}};
  for (const auto& [i, j] : ring) face.emplace_back(-0.0296 + 0.01973 * i, -0.0296 + 0.01973 * j, 0);
  std::vector<Pose> quarter, half;
  for (int k = 0; k < 4; ++k) {
    quarter.emplace_back(rotation_from_rodrigues(Vec3(0, 0, k * M_PI / 2)), Vec3::Zero());
    if (k % 2 == 0) half.push_back(quarter.back());
  }
  const Vec3 facing(0, 0, 1);
  synthetic::Rng rng(3501);
  constexpr int kTrials = 40;
  constexpr double kNoisePx = 0.3;
  // A reading is the truth up to a declared symmetry when its pose puts the pips where the
  // truth's image under one of them does, within this (normalized; 1 px).
  constexpr double kSamePx = 1.0;
  int decided = 0, symmetric_image = 0, half_ambiguous = 0, none_ambiguous = 0;
  for (int k = 0; k < kTrials; ++k) {
    const FlatTrial t = make_flat_trial(rng, face, 20, kNoisePx);
    MatchOptions options;
    options.noise = kNoisePx / kFocal;
    options.facing = &facing;
    none_ambiguous += match_points(t.object, t.image, options).ambiguous;
    options.symmetries = half;
    half_ambiguous += match_points(t.object, t.image, options).ambiguous;
    options.symmetries = quarter;
    const MatchResult m = match_points(t.object, t.image, options);
    ASSERT_TRUE(m.pose.ok()) << k;
    decided += !m.ambiguous;
    symmetric_image += symmetry_between(t.cam_from_object, m.pose.cam_from_object, quarter,
                                        face, kSamePx / kFocal) != nullptr;
  }
  EXPECT_EQ(none_ambiguous, kTrials);
  EXPECT_EQ(half_ambiguous, kTrials);
  EXPECT_GE(decided, kTrials - 2);  // the planar pose's second minimum may still fit as well
  EXPECT_EQ(symmetric_image, kTrials);
}

// The cube's rotation group: 24 distinct rotations, the identity first, each carrying the
// cube's corners onto themselves; a reflection does not.
TEST(Symmetry, TheCubeHasTwentyFourRotations) {
  const Vec3 centre(-0.042, 0.042, 0.042);
  std::vector<Vec3> corners;
  for (int k = 0; k < 8; ++k)
    corners.push_back(centre + 0.042 * Vec3(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1));
  const std::vector<Pose> group = cube_symmetries(centre);
  ASSERT_EQ(group.size(), 24u);
  EXPECT_TRUE(group.front().rotation.isIdentity(0));
  for (size_t a = 0; a < group.size(); ++a) {
    EXPECT_NEAR(group[a].rotation.determinant(), 1, 1e-12);
    EXPECT_TRUE(maps_onto_itself(corners, group[a], 1e-9)) << a;
    for (size_t b = a + 1; b < group.size(); ++b)
      EXPECT_GT((group[a].rotation - group[b].rotation).norm(), 0.5) << a << " " << b;
  }
  // A mirror through the centre maps the corners, but is no rotation: it is not in the group,
  // and a chiral point set (one pip off the face's axes) is not mapped by it.
  const Mat3 flip = Vec3(-1, 1, 1).asDiagonal();
  const Pose mirror(flip, centre - flip * centre);
  EXPECT_TRUE(maps_onto_itself(corners, mirror, 1e-9));
  std::vector<Vec3> chiral = corners;
  chiral.push_back(centre + Vec3(0.03, 0.01, 0.042));
  EXPECT_FALSE(maps_onto_itself(chiral, mirror, 1e-6));
}

}  // namespace
}  // namespace artrack
