// The generated sequences of object_bench's seeded mode (tests/common/object_scenes.hpp).
#include "common/object_scenes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <utility>

#include "artrack/detect/blobs.hpp"

namespace artrack::testing {
namespace {

TEST(ObjectScenes, SameSeedSameSequence) {
  const GeneratedSequence a = generate_sequence(7, 6), b = generate_sequence(7, 6);
  ASSERT_EQ(a.gray.size(), 6u) << "no OSMesa context";
  ASSERT_EQ(b.gray.size(), 6u);
  EXPECT_EQ(a.object, b.object);
  EXPECT_EQ(a.print, b.print);
  EXPECT_EQ(a.path, b.path);
  EXPECT_EQ(a.background, b.background);
  for (size_t f = 0; f < a.gray.size(); ++f) {
    EXPECT_EQ(cv::norm(a.gray[f], b.gray[f], cv::NORM_INF), 0) << "frame " << f;
    EXPECT_EQ(a.truth[f].rotation, b.truth[f].rotation);
    EXPECT_EQ(a.truth[f].translation, b.truth[f].translation);
  }
  const GeneratedSequence c = generate_sequence(8, 6);
  EXPECT_GT(cv::norm(a.gray[0], c.gray[0], cv::NORM_INF), 0);
  EXPECT_EQ(visible_corner_error_px(a, 3, a.truth[3]), 0.0);
}

// Every model is wound consistently: each edge of a closed model is shared by two faces that
// run along it in opposite directions (an open box's rim edges have one face).
TEST(ObjectScenes, ModelsAreWoundConsistently) {
  std::map<std::string, int> seen;
  for (std::uint32_t seed = 1; seed <= 60; ++seed) {
    const GeneratedSequence s = generate_sequence(seed, 1, false);
    ++seen[s.object];
    std::map<std::pair<int, int>, int> directed;
    for (const auto& face : s.model.faces)
      for (size_t k = 0; k < face.size(); ++k) ++directed[{face[k], face[(k + 1) % face.size()]}];
    for (const auto& [edge, n] : directed) {
      EXPECT_EQ(n, 1) << s.object << " seed " << seed;
      if (s.object != "open_box") {
        EXPECT_EQ(directed.count({edge.second, edge.first}), 1u) << s.object << " seed " << seed;
      }
    }
  }
  EXPECT_EQ(seen.size(), 5u);  // box, l_block, house, die, open_box
}

// The dot targets join the library without moving the edge objects' draws: with
// Library::all a seed that draws an edge object draws the very sequence Library::objects gives
// it, and the others draw one of the four dot targets, tracked by their blobs.
TEST(ObjectScenes, DotTargetsLeaveTheEdgeObjectsDrawsAlone) {
  std::set<std::string> dots;
  int edge_seeds = 0;
  for (std::uint32_t seed = 1; seed <= 60; ++seed) {
    const GeneratedSequence a = generate_sequence(seed, 8, false, Library::all);
    if (draws_dot_target(seed)) {
      EXPECT_TRUE(a.dots) << "seed " << seed;
      EXPECT_EQ(a.model.detector, detect::TargetModel::PointDetector::bright_blobs);
      EXPECT_EQ(a.print, "dots");
      EXPECT_EQ(a.scored.size(), a.truth.size());
      dots.insert(a.object);
      continue;
    }
    ++edge_seeds;
    const GeneratedSequence b = generate_sequence(seed, 8, false, Library::objects);
    EXPECT_FALSE(a.dots);
    EXPECT_EQ(a.object, b.object) << "seed " << seed;
    EXPECT_EQ(a.print, b.print);
    EXPECT_EQ(a.light, b.light);
    EXPECT_EQ(a.path, b.path);
    EXPECT_EQ(a.distractor, b.distractor);
    EXPECT_EQ(a.background, b.background);
    EXPECT_EQ(a.in_view, b.in_view);
    for (size_t f = 0; f < a.truth.size(); ++f) {
      EXPECT_EQ(a.truth[f].rotation, b.truth[f].rotation) << "seed " << seed << " frame " << f;
      EXPECT_EQ(a.truth[f].translation, b.truth[f].translation);
    }
  }
  EXPECT_GT(edge_seeds, 20);
  EXPECT_EQ(dots, (std::set<std::string>{"plate4", "plate5", "constellation", "dot_die"}));
}

// A rendered dot lies where the model says: the blob detector finds the dots a frame shows
// within half a pixel of their true projections (the texture's half-texel convention, the light
// sources' billboards). Two in three, not all: a light source over a bright part of the
// background photo merges with it.
TEST(ObjectScenes, RenderedDotsAreWhereTheModelPutsThem) {
  std::set<std::string> checked;
  for (std::uint32_t seed = 1; seed <= 40 && checked.size() < 4; ++seed) {
    const GeneratedSequence plan = generate_sequence(seed, 1, false, Library::dots);
    if (checked.count(plan.object) || plan.in_view[0] < 1 || plan.distractor != "none") continue;
    const GeneratedSequence s = generate_sequence(seed, 1, true, Library::dots);
    ASSERT_EQ(s.gray.size(), 1u) << "no OSMesa context";
    checked.insert(s.object);
    const std::vector<cv::Point2d> blobs = detect::detect_blobs(s.gray[0]);
    size_t found = 0;
    for (int id : s.scored[0]) {
      const Vec2 c = s.camera.project(s.truth[0] * s.dot.points[static_cast<size_t>(id)]);
      double nearest = 1e9;
      for (const cv::Point2d& b : blobs) nearest = std::min(nearest, std::hypot(b.x - c.x(), b.y - c.y()));
      found += nearest < 0.5;
    }
    EXPECT_GE(3 * found, 2 * s.scored[0].size()) << s.object << " seed " << seed;
  }
  EXPECT_EQ(checked.size(), 4u);
}

TEST(ObjectScenes, InViewIsTheOutlineShareInTheImage) {
  bool orbit = false, out = false;
  for (std::uint32_t seed = 1; seed <= 200 && !(orbit && out); ++seed) {
    const GeneratedSequence s = generate_sequence(seed, 40, false);
    if (s.path == "orbit" && !orbit) {
      orbit = true;
      EXPECT_NEAR(s.in_view[0], 1.0, 1e-12) << "seed " << seed;
      EXPECT_GT(*std::min_element(s.in_view.begin(), s.in_view.end()), 0.99) << "seed " << seed;
    }
    if (s.path.rfind("pan_", 0) == 0 && *std::min_element(s.in_view.begin(), s.in_view.end()) < 0.05) {
      out = true;  // wholly out at the turn of the pan, in view at its start and end
      EXPECT_GT(s.in_view.front(), 0.95) << "seed " << seed;
      EXPECT_GT(s.in_view.back(), 0.95) << "seed " << seed;
      EXPECT_LT(s.in_view[17], 0.5) << "seed " << seed;
    }
  }
  EXPECT_TRUE(orbit);
  EXPECT_TRUE(out);
  // Moved far to the side, the object is out of the image.
  const GeneratedSequence s = generate_sequence(3, 1, false);
  Pose away = s.truth[0];
  away.translation.x() += 2 * away.translation.z();
  EXPECT_EQ(outline_in_view(s.model, s.camera, s.size, away), 0.0);
  // Half behind a panel covering the image's left half: the share behind it is reported.
  double hidden = 0;
  const double seen = outline_in_view(s.model, s.camera, s.size, s.truth[0], cv::Rect2d(0, 0, 320, 480), &hidden);
  EXPECT_NEAR(seen + hidden, 1.0, 1e-9);
  EXPECT_GT(hidden, 0.0);
}

}  // namespace
}  // namespace artrack::testing
