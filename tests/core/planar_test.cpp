// Planar pose: both minima of the two-fold ambiguity, best first.
#include <gtest/gtest.h>

#include <algorithm>

#include "artrack/core/planar.hpp"
#include "artrack/core/synthetic.hpp"
#include "matchers.hpp"

namespace artrack {
namespace {

using testing::kExactRelativeTranslation;
using testing::kExactRotationRad;
using testing::PoseNear;

std::vector<Vec3> chessboard(int cols, int rows, double square) {
  std::vector<Vec3> points;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) points.emplace_back(c * square, r * square, 0.0);
  return points;
}

TEST(Planar, IsExactOnNoiseFreeTagsAndBoards) {
  synthetic::Rng rng(51);
  const std::vector<std::vector<Vec3>> targets = {synthetic::tag_corners(10), chessboard(3, 3, 4),
                                                  chessboard(9, 6, 2.5)};
  for (const auto& target : targets)
    for (int trial = 0; trial < 300; ++trial) {
      // Up to 80 degrees of tilt, 3 to 12 target sizes away, anywhere in the view.
      const auto problem = synthetic::planar_scene(rng, target, 30.0 + trial % 90, 1.4, 0.0);
      const PoseResult result = planar_pose(problem.object, problem.image_normalized);
      ASSERT_EQ(result.status, Status::ok) << result.message;
      EXPECT_TRUE(PoseNear(problem.cam_from_object, result.cam_from_object,
                           kExactRotationRad, kExactRelativeTranslation));
      EXPECT_LT(result.residual_rms, 1e-10);
    }
}

TEST(Planar, OneOfTheTwoMinimaIsTheTruePoseUnderNoise) {
  // 1 px noise on a tag 133 px wide: near fronto-parallel views are where the ambiguity bites,
  // and the second solution is there for a tracker to pick by continuity.
  synthetic::Rng rng(52);
  constexpr int kTrials = 1000;
  constexpr double kToleranceRad = 0.15;
  int best_right = 0, any_right = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const auto problem = synthetic::planar_scene(rng, synthetic::tag_corners(10), 60, 1.0, 1.0);
    PlanarOptions options;
    options.refine_with_oi = true;
    const PoseResult result = planar_pose(problem.object, problem.image_normalized, options);
    ASSERT_EQ(result.status, Status::ok);
    ASSERT_EQ(result.alternatives.size(), 1u);
    const double e0 = rotation_error_rad(problem.cam_from_object.rotation,
                                         result.cam_from_object.rotation);
    const double e1 = rotation_error_rad(problem.cam_from_object.rotation,
                                         result.alternatives[0].cam_from_object.rotation);
    best_right += e0 < kToleranceRad;
    any_right += std::min(e0, e1) < kToleranceRad;
    // Best first.
    EXPECT_LE(result.residual_rms, result.alternatives[0].residual_rms);
  }
  EXPECT_GE(any_right, kTrials - 1);      // measured: 1000 of 1000
  EXPECT_GE(best_right, 0.98 * kTrials);  // measured: 989 to 997 of 1000 (seeds)
}

TEST(Planar, AcceptsTiltedObjectPlanesNotJustZEqualsZero) {
  synthetic::Rng rng(53);
  const Pose object_from_board(synthetic::random_rotation(rng), Vec3(1, 2, 3));
  std::vector<Vec3> board;
  for (const Vec3& p : chessboard(4, 3, 3)) board.push_back(object_from_board * p);
  for (int trial = 0; trial < 50; ++trial) {
    // planar_scene puts z = 0 points in front; express them in the tilted object frame.
    auto problem = synthetic::planar_scene(rng, chessboard(4, 3, 3), 40, 1.0, 0.0);
    problem.object = board;
    problem.cam_from_object = problem.cam_from_object * object_from_board.inverse();
    const PoseResult result = planar_pose(problem.object, problem.image_normalized);
    ASSERT_EQ(result.status, Status::ok);
    EXPECT_TRUE(PoseNear(problem.cam_from_object, result.cam_from_object, kExactRotationRad,
                         kExactRelativeTranslation));
  }
}

TEST(Planar, RejectsNonCoplanarAndCollinearPoints) {
  const std::vector<Vec3> tetra{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::vector<Vec2> image{{0, 0}, {0.1, 0}, {0, 0.1}, {0.02, 0.02}};
  const PoseResult a = planar_pose(tetra, image);
  EXPECT_EQ(a.status, Status::degenerate);
  EXPECT_NE(std::string(a.message).find("not coplanar"), std::string::npos);
  const std::vector<Vec3> line{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  EXPECT_EQ(planar_pose(line, image).status, Status::degenerate);
}

}  // namespace
}  // namespace artrack
