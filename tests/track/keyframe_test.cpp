// Relocalization from a keyframe (track/keyframe.hpp): the print's ORB features of a frame at a
// known pose, placed on their faces, matched into a later frame, and the pose from those
// matches; then the tracker that uses it after a loss. On the generated benchmark's rendered
// sequences (tests/common/object_scenes.hpp) with their exact truth. Seeds 7200-7399: none of
// them was used to develop the relocalization.
#include "artrack/track/keyframe.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "artrack/detect/model_file.hpp"
#include "artrack/track/object_tracker.hpp"
#include "common/object_scenes.hpp"

namespace artrack::track {
namespace {

using testing::GeneratedSequence;

using testing::face_normals;
using testing::faces_seen;

// A keyframe at the truth of frame 0, relocalized into frame kLater of the same sequence (the
// object moved and turned since): the pose is ok in at least kOkShare of the printed sequences
// whose object is in view and not blurred, and at least kWithinShare of the ok poses are within
// kRelocPx of the truth (mean visible-vertex distance). Not all: a print of repeated marks
// (pips) can match a face turned elsewhere, and the relocalized pose is only a start that the
// edges refine and their verdict decides on.
TEST(Keyframe, RelocalizesAPrintedObjectFramesLater) {
  constexpr std::uint32_t kFirstSeed = 7200;
  constexpr int kLater = 8;
  constexpr double kRelocPx = 3.0;
  constexpr double kOkShare = 0.5;
  constexpr double kWithinShare = 0.8;
  int sequences = 0, ok = 0, within = 0;
  double worst = 0;
  for (std::uint32_t seed = kFirstSeed; seed < kFirstSeed + 120 && sequences < 16; ++seed) {
    const GeneratedSequence s = testing::generate_sequence(seed, kLater + 1);
    ASSERT_FALSE(s.gray.empty()) << "no OSMesa context";
    if (s.print == "plain" || s.path == "fast") continue;  // nothing printed; motion blur
    if (!(s.in_view[0] >= 0.9 && s.in_view[kLater] >= 0.9 && !s.occluded[0] && !s.occluded[kLater]))
      continue;
    ++sequences;
    const std::vector<Vec3> n = face_normals(s);
    Keyframe k;
    store_keyframe(k, s.gray[0], s.truth[0], faces_seen(s, s.truth[0]));
    const Relocalization r = relocalize(k, s.gray[kLater], {&s.model.points, &s.model.faces, &n}, s.camera);
    if (!r.ok) continue;
    ++ok;
    const double e = testing::visible_corner_error_px(s, kLater, r.pose);
    worst = std::max(worst, e);
    within += e <= kRelocPx;
  }
  ASSERT_GE(sequences, 8);
  EXPECT_GE(ok, kOkShare * sequences) << ok << " of " << sequences;
  EXPECT_GE(within, kWithinShare * ok) << within << " of " << ok << " within; worst " << worst << " px";
}

// Matched into a frame no rigid motion gives (the frame mirrored left to right: ORB's
// descriptors are not mirror-invariant, where a turned view would match), a pose off the truth
// by more than 5 px is rare: at most kFalseShare of the printed sequences. Not never: a print
// of repeated or symmetric marks matches its own mirror image in part (the first run, on seeds
// 7200-7259, gave one such pose in 6, with 13 inliers). That is why a relocalized pose is only a
// start: the tracker draws it only where the edges' verdict vouches for it.
TEST(Keyframe, RarelyFindsAPoseInAMirroredFrame) {
  constexpr double kFalseShare = 0.25;
  int tried = 0, off = 0;
  for (std::uint32_t seed = 7200; seed < 7320 && tried < 12; ++seed) {
    const GeneratedSequence s = testing::generate_sequence(seed, 2);
    ASSERT_FALSE(s.gray.empty()) << "no OSMesa context";
    if (s.print == "plain" || s.in_view[0] < 0.9) continue;
    ++tried;
    const std::vector<Vec3> n = face_normals(s);
    Keyframe k;
    store_keyframe(k, s.gray[0], s.truth[0], faces_seen(s, s.truth[0]));
    cv::Mat other;
    cv::flip(s.gray[1], other, 1);
    const Relocalization r = relocalize(k, other, {&s.model.points, &s.model.faces, &n}, s.camera);
    off += r.ok && testing::visible_corner_error_px(s, 1, r.pose) > 5.0;
  }
  ASSERT_EQ(tried, 12);
  EXPECT_LE(off, kFalseShare * tried) << off << " of " << tried;
}

// The tracker after a loss: on sequences whose printed object leaves through a border and comes
// back (the pan paths), tracked from the perturbed first pose, relocalization adds right and
// tracked frames (within 2 px) and no more than kExtraWrong wrong and tracked ones (over 5 px)
// than the same tracker without it.
TEST(Keyframe, TheTrackerFindsAPannedObjectAgain) {
  constexpr int kExtraWrong = 2;
  int right[2] = {0, 0}, wrong[2] = {0, 0}, sequences = 0;
  for (std::uint32_t seed = 7200; seed < 7400 && sequences < 6; ++seed) {
    const GeneratedSequence s = testing::generate_sequence(seed);
    ASSERT_FALSE(s.gray.empty()) << "no OSMesa context";
    if (s.print == "plain" || s.path.rfind("pan_", 0) != 0) continue;
    ++sequences;
    for (int reloc = 0; reloc < 2; ++reloc) {
      TrackingOptions tracking;
      tracking.use_points = false;
      tracking.edges = TrackingOptions::Edges::outline;
      tracking.search_budget_ms = 0;  // bounded by the basis count: the same under a sanitizer
      tracking.relocalize = reloc == 1;
      tracking.initial_cam_from_target = testing::perturbed_first_pose(s);
      ObjectTracker tracker(s.model, tracking, s.camera);
      TargetState state = tracker.initial_state();
      for (size_t f = 0; f < s.gray.size(); ++f) {
        const ObjectTrack t = tracker.track(state, {}, &s.gray[f]);
        if (t.status != TargetStatus::ok || t.uncertain) continue;
        const double e = testing::visible_corner_error_px(s, static_cast<int>(f), t.cam_from_target);
        right[reloc] += e <= 2.0;
        wrong[reloc] += e > 5.0;
      }
    }
  }
  ASSERT_EQ(sequences, 6);
  EXPECT_GT(right[1], right[0]) << "right and tracked: " << right[1] << " with, " << right[0] << " without";
  EXPECT_LE(wrong[1], wrong[0] + kExtraWrong) << "wrong and tracked: " << wrong[1] << " with, " << wrong[0]
                                              << " without";
  std::printf("right and tracked %d / %d, wrong and tracked %d / %d (with / without relocalization)\n",
              right[1], right[0], wrong[1], wrong[0]);
}

}  // namespace
}  // namespace artrack::track
