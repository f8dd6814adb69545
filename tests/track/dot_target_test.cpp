// Dot targets as DeMenthon & Davis 1995 track them (sec. 17: unlabeled light sources matched by
// the minimum deformation and the previous pose): rendered flat plates and a 3D constellation
// among spurious bright spots (tests/common/dot_scenes.hpp), tracked from their blobs without a
// first pose. Development seeds are 1-99; these tests run seeds 4001 onwards, which were not
// used to choose any rule or threshold.
#include <gtest/gtest.h>

#include <cstdio>

#include "common/dot_scenes.hpp"

namespace artrack::testing {
namespace {

// Of the frames with every dot in view, the share drawn within kRightPx; none drawn beyond
// kWrongPx. The search is bounded by its count of bases here (a loaded machine does not change
// the figures); the budget in milliseconds is PlanarCorrespondence.TheSearchKeepsItsBudget's.
constexpr double kMinRightShare = 0.9, kMinRightShareGiven = 0.75;

DotFigures run(DotTarget target, int spurious, unsigned seed, bool from_first_pose) {
  DotScene scene;
  scene.target = target;
  scene.spurious = spurious;
  scene.seed = seed;
  scene.frames = 30;
  const DotSequence s = render_dots(scene);
  const DotFigures f = track_dots(s, from_first_pose, 0);  // bounded by bases: deterministic
  std::printf("[ figures  ] %s, %d spurious, seed %u%s: %d/%d in view drawn right, %d wrong "
              "drawn, %d uncertain, worst right %.2f px, worst search %.1f ms\n",
              to_string(target).c_str(), spurious, seed, from_first_pose ? " (first pose)" : "",
              f.right_in_view, f.in_view, f.wrong_drawn, f.uncertain, f.worst_right_px,
              f.worst_search_ms);
  return f;
}

// Among a hundred spurious spots a five-dot plate is mostly uncertain, not drawn: chance
// readings of five of the frame's ~100 spots fit as well as the plate does (the false-alarm
// count); the eleven-dot grid is told apart, but spots merged with its dots leave residuals
// the centroid noise does not explain in some frames (uncertain too). Nothing is drawn wrong.
TEST(DotTargets, AFlatAsymmetricPlateIsFoundAndTrackedAmongSpuriousSpots) {
  for (int spurious : {0, 30, 100})
    for (DotTarget target : {DotTarget::plate5, DotTarget::plate_grid}) {
      const DotFigures f = run(target, spurious, 4001 + spurious, false);
      EXPECT_EQ(f.wrong_drawn, 0);
      if (spurious <= 30) EXPECT_GE(f.right_in_view, kMinRightShare * f.in_view);
    }
}

// A rectangle of four dots looks the same turned by half a turn: found without a first pose it
// is posed but uncertain (never drawn, right or wrong); from a first pose the user vouches for,
// it is tracked (kMinRightShareGiven: in the frames where a spurious spot merges with a dot the
// detector has three of the four, and the track is lost and found again).
TEST(DotTargets, ASymmetricPlateIsUncertainUntilAFirstPoseDecides) {
  const DotFigures free = run(DotTarget::plate4, 30, 4101, false);
  EXPECT_EQ(free.wrong_drawn, 0);
  EXPECT_EQ(free.drawn, 0);
  EXPECT_GE(free.uncertain, kMinRightShare * free.in_view);
  const DotFigures given = run(DotTarget::plate4, 30, 4101, true);
  EXPECT_EQ(given.wrong_drawn, 0);
  EXPECT_GE(given.right_in_view, kMinRightShareGiven * given.in_view);
}

TEST(DotTargets, AConstellationOfLightSourcesIsTrackedFromItsFirstPose) {
  const DotFigures f = run(DotTarget::constellation, 30, 4201, true);
  EXPECT_EQ(f.wrong_drawn, 0);
  EXPECT_GE(f.right_in_view, kMinRightShare * f.in_view);
}

}  // namespace
}  // namespace artrack::testing
