// The generated sequences of object_bench's seeded mode (tests/common/object_scenes.hpp).
#include "common/object_scenes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <utility>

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
