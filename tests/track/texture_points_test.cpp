// Texture points (track/texture_points.hpp): seeded on the visible faces at a pose, followed by
// pyramidal LK with the forward-backward check, and the pose they give, on the generated
// benchmark's rendered sequences (tests/common/object_scenes.hpp) with their exact truth.
// Seeds 5000-5059: none of them was used to develop the tracker.
#include "artrack/track/texture_points.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "artrack/detect/model_file.hpp"
#include "common/object_scenes.hpp"

namespace artrack::track {
namespace {

using testing::GeneratedSequence;

using testing::face_normals;
using testing::faces_seen;

bool printed(const GeneratedSequence& s) { return s.print != "plain"; }

// Seeded at the true pose, every point lies on its face's plane and projects where it was found.
TEST(TexturePoints, SeededPointsLieOnTheirFacesWhereTheyWereFound) {
  int sequences = 0, points = 0;
  for (std::uint32_t seed = 5000; seed < 5060 && sequences < 8; ++seed) {
    const GeneratedSequence s = testing::generate_sequence(seed, 1);
    ASSERT_FALSE(s.gray.empty()) << "no OSMesa context";
    if (!printed(s)) continue;
    ++sequences;
    const std::vector<Vec3> n = face_normals(s);
    TextureTrack track;
    seed_texture(track, s.gray[0], s.truth[0], faces_seen(s, s.truth[0]),
                 {&s.model.points, &s.model.faces, &n}, s.camera);
    for (const TexturePoint& p : track.points) {
      ++points;
      ASSERT_GE(p.face, 0);
      const Vec3& a = s.model.points[static_cast<size_t>(s.model.faces[static_cast<size_t>(p.face)][0])];
      EXPECT_NEAR(n[static_cast<size_t>(p.face)].dot(p.model - a), 0, 1e-9) << "seed " << seed;
      EXPECT_LT(texture_residual_px(p, s.truth[0], s.camera), 1e-6) << "seed " << seed;
    }
    EXPECT_EQ(track.frame.size(), s.gray[0].size());
  }
  EXPECT_EQ(sequences, 8);
  EXPECT_GT(points, 8 * 10);  // printed faces give points
}

// A face with nothing printed on it gives no points: a uniform frame seeds none.
TEST(TexturePoints, AnUntexturedFrameGivesNoPoints) {
  const GeneratedSequence s = testing::generate_sequence(5000, 1, false);
  const std::vector<Vec3> n = face_normals(s);
  const cv::Mat flat(s.size, CV_8U, cv::Scalar(128));
  TextureTrack track;
  std::vector<bool> all(s.model.faces.size(), true);
  seed_texture(track, flat, s.truth[0], all, {&s.model.points, &s.model.faces, &n}, s.camera);
  EXPECT_TRUE(track.points.empty());
}

// The points give the next frame's pose: seeded at the truth of frame 0, followed into frame 1,
// started from frame 0's truth. Where the pose is ok it is within kNextFramePx of the truth (mean
// visible-vertex distance; the tracker's agreement distance, kTextureAgreePx in
// object_tracker.cpp), and it is ok in most sequences whose faces gave kRichPoints points.
// (Followed a second frame without seeding again, it was up to 2.8 px off on these seeds: LK
// drifts along curved print. The tracker places its points again at every vouched pose and
// uses them at most one frame past one.)
TEST(TexturePoints, FollowedPointsGiveTheNextFramesPose) {
  constexpr double kNextFramePx = 2.0;
  constexpr double kOkShare = 0.75;
  constexpr size_t kRichPoints = 20;
  int rich = 0, ok = 0, rich_ok = 0, within = 0, sequences = 0;
  double worst = 0;
  for (std::uint32_t seed = 5000; seed < 5120 && sequences < 20; ++seed) {
    const GeneratedSequence s = testing::generate_sequence(seed, 2);
    ASSERT_FALSE(s.gray.empty()) << "no OSMesa context";
    if (!printed(s) || s.path == "fast") continue;  // motion blur smears the print
    if (!(s.in_view[0] >= 0.9 && s.in_view[1] >= 0.9 && !s.occluded[0] && !s.occluded[1])) continue;
    ++sequences;
    const std::vector<Vec3> n = face_normals(s);
    TextureTrack track;
    seed_texture(track, s.gray[0], s.truth[0], faces_seen(s, s.truth[0]),
                 {&s.model.points, &s.model.faces, &n}, s.camera);
    const std::vector<TexturePoint> followed = follow_texture(track, s.gray[1]);
    const TexturePose pose = pose_from_texture(followed, s.truth[0], s.camera);
    rich += track.points.size() >= kRichPoints;
    if (!pose.ok) continue;
    ++ok;
    rich_ok += track.points.size() >= kRichPoints;
    const double e = testing::visible_corner_error_px(s, 1, pose.pose);
    worst = std::max(worst, e);
    within += e <= kNextFramePx;
  }
  ASSERT_GE(sequences, 10);
  ASSERT_GE(rich, 4);
  EXPECT_GE(rich_ok, kOkShare * rich) << rich_ok << " of " << rich;
  EXPECT_EQ(within, ok) << "worst " << worst << " px";
}

// The forward-backward check: followed into a frame of something else (the frame turned
// upside down), the points are not found, and no pose is ok.
TEST(TexturePoints, PointsAreNotFoundInAnotherImage) {
  for (std::uint32_t seed = 5000; seed < 5060; ++seed) {
    const GeneratedSequence s = testing::generate_sequence(seed, 2);
    if (!printed(s)) continue;
    const std::vector<Vec3> n = face_normals(s);
    TextureTrack track;
    seed_texture(track, s.gray[0], s.truth[0], faces_seen(s, s.truth[0]),
                 {&s.model.points, &s.model.faces, &n}, s.camera);
    if (track.points.size() < 20) continue;
    cv::Mat other;
    cv::flip(s.gray[1], other, -1);
    const std::vector<TexturePoint> followed = follow_texture(track, other);
    EXPECT_FALSE(pose_from_texture(followed, s.truth[0], s.camera).ok) << "seed " << seed;
    EXPECT_LT(followed.size(), track.points.size() / 2) << "seed " << seed;
    return;
  }
  FAIL() << "no printed sequence with 20 points";
}

}  // namespace
}  // namespace artrack::track
