// A die as a point model (tests/common/dot_scenes.hpp's die: an 84 mm black cube with 12 white
// pips on each face, as ViSP's die): only the pips of faces turned to the camera are expected
// (track/spot_faces.hpp), and the cube's 24 rotations are declared, so that readings that are
// symmetric images of each other are one answer while readings no declared symmetry relates
// stay uncertain. Development seeds are 1-99 and 1000-1039 (dots_bench); these tests run seeds
// 4301 onwards, which were not used to choose any rule or threshold.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "artrack/core/correspondence.hpp"
#include "artrack/detect/blobs.hpp"
#include "artrack/track/spot_faces.hpp"
#include "common/dot_scenes.hpp"

namespace artrack::testing {
namespace {

// The share of in-view frames a die without a first pose must be drawn right in (within
// kRightPx modulo its symmetries), at 0 and 30 spurious spots; none drawn beyond kWrongPx.
constexpr double kMinDieRightShare = 0.6;
// The tracker's face angle: pips of faces seen within 65 degrees are expected.
const double kSeenCos = std::cos(65 * M_PI / 180);

DotSequence die_sequence(unsigned seed, int spurious, int frames) {
  DotScene scene;
  scene.target = DotTarget::die;
  scene.spurious = spurious;
  scene.seed = seed;
  scene.frames = frames;
  return render_dots(scene);
}

detect::TargetModel die_model(const DotSequence& s) {
  detect::TargetModel model;
  model.kind = detect::TargetModel::Kind::corner_object;
  model.detector = detect::TargetModel::PointDetector::bright_blobs;
  model.points = s.points;
  model.faces = s.faces;
  return model;
}

// The image distance of a pose's nearest symmetric image from the truth, over the scored pips.
double error_px(const DotSequence& s, size_t frame, const Pose& pose) {
  double best = std::numeric_limits<double>::infinity();
  for (const Pose& sym : s.symmetries) {
    double e = 0;
    for (int id : s.scored[frame])
      e += (s.camera.project(pose * sym * s.points[id]) - s.camera.project(s.truth[frame] * s.points[id]))
               .norm();
    best = std::min(best, e / static_cast<double>(s.scored[frame].size()));
  }
  return best;
}

// The whole-frame search over one frame's spots: with the cube's rotations declared, the
// readings of a face turned by a quarter turn, and those of the other faces, are one answer,
// and the answer is decided (it is the truth up to a symmetry); without them declared, the
// same frames are all uncertain. A wrong reading is never decided.
TEST(Die, SymmetricReadingsAreOneAnswerAndOthersStayUncertain) {
  int frames = 0, decided_right = 0, decided_wrong = 0, undeclared_decided = 0;
  for (unsigned seed = 4301; seed < 4321; ++seed) {
    const DotSequence s = die_sequence(seed, 30, 1);
    if (!s.all_visible[0]) continue;
    ++frames;
    const detect::TargetModel model = die_model(s);
    const std::vector<cv::Point2d> spots = detect::detect_blobs(s.gray[0]);
    MatchOptions options;
    options.noise = s.camera.normalized_length(0.5);
    options.max_bases = 60'000;
    const track::SpotFaces declared(model, track::SpotFaces::outward_normals(model), s.symmetries);
    const track::SpotReading r = declared.search(s.camera, spots, options, 14, kSeenCos);
    const track::SpotFaces undeclared(model, track::SpotFaces::outward_normals(model), {});
    const track::SpotReading u = undeclared.search(s.camera, spots, options, 14, kSeenCos);
    const double e = r.ok ? error_px(s, 0, r.cam_from_target) : kNaN;
    std::printf("[ figures  ] seed %u: declared %s %.2f px (%d rivals), undeclared %s (%d rivals)\n",
                seed, r.ok ? (r.ambiguous ? "uncertain" : "decided") : "none", e, r.rivals,
                u.ok ? (u.ambiguous ? "uncertain" : "decided") : "none", u.rivals);
    if (r.ok && !r.ambiguous) {
      decided_right += e <= kRightPx;
      decided_wrong += e > kWrongPx;
    }
    undeclared_decided += u.ok && !u.ambiguous;
  }
  ASSERT_GE(frames, 10);
  EXPECT_EQ(decided_wrong, 0);
  EXPECT_GE(decided_right, kMinDieRightShare * frames);
  EXPECT_EQ(undeclared_decided, 0);
}

// Rendered die sequences among 0, 30 and 100 spurious spots, tracked from their blobs without a
// first pose: never drawn wrong, and drawn right in most in-view frames where the clutter is
// moderate.
TEST(Die, IsTrackedWithoutAFirstPoseAndNeverDrawnWrong) {
  for (int spurious : {0, 30, 100}) {
    const DotSequence s = die_sequence(4401 + static_cast<unsigned>(spurious), spurious, 30);
    const DotFigures f = track_dots(s, false, 0);  // bounded by bases: deterministic
    std::printf("[ figures  ] die, %d spurious: %d/%d in view drawn right, %d wrong drawn, %d "
                "uncertain, worst right %.2f px\n",
                spurious, f.right_in_view, f.in_view, f.wrong_drawn, f.uncertain, f.worst_right_px);
    EXPECT_EQ(f.wrong_drawn, 0) << spurious;
    if (spurious <= 30) {
      EXPECT_GE(f.right_in_view, kMinDieRightShare * f.in_view) << spurious;
    }
  }
}

}  // namespace
}  // namespace artrack::testing
