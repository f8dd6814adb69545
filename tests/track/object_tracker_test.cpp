// The corner_object tracker (track/object_tracker.hpp) on rendered sequences with known poses
// (tests/common/rendered_objects.hpp: a cube printed like ViSP's puzzle cube, each face split in
// four shades, so the faces carry straight seams parallel to the edges, half a cube away, over
// a cluttered background, rendered by our GL renderer on real OSMesa and composited). The
// tracker starts from a perturbed first pose, or from none.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <map>
#include <Eigen/Cholesky>
#include <random>

#include "artrack/core/metrics.hpp"
#include "artrack/core/synthetic.hpp"
#include "artrack/detect/chessboard.hpp"
#include "artrack/detect/model_file.hpp"
#include "artrack/render/composite.hpp"
#include "artrack/render/gl_context.hpp"
#include "artrack/render/renderer.hpp"
#include "artrack/track/object_tracker.hpp"
#include "artrack/track/pose_stage.hpp"
#include "common/rendered_objects.hpp"

namespace artrack {
namespace {

constexpr int kFrames = testing::kSceneFrames;
using testing::kOccludedFrom;
using testing::kOccludedTo;
using testing::Scene;
using Sequence = testing::RenderedSequence;
using synthetic::look_at;

Camera test_camera() { return testing::rendered_camera(); }

// Each scene rendered once, on first use, for every test that needs it.
const Sequence& rendered(Scene scene) {
  static std::map<Scene, Sequence> cache;
  auto it = cache.find(scene);
  if (it == cache.end()) it = cache.emplace(scene, testing::render_sequence(scene)).first;
  return it->second;
}
const Sequence& sequence() { return rendered(Scene::orbit); }
const Sequence& panned_sequence() { return rendered(Scene::pan_out); }
const Sequence& occluded_sequence() { return rendered(Scene::occluded); }
const Sequence& plate_sequence() { return rendered(Scene::on_plate); }
const Sequence& l_block_sequence() { return rendered(Scene::l_block); }
const Sequence& beam_sequence() { return rendered(Scene::beam); }

// A tracked object: its model and how it is tracked.
// The whole-frame search bounded by its basis count, not the clock (search_budget_ms 0): the
// same search on any machine, under a sanitizer too. The clock budget has its own test.
track::TrackingOptions untimed() {
  track::TrackingOptions tracking;
  tracking.search_budget_ms = 0;
  return tracking;
}

struct Target {
  detect::TargetModel model;
  track::TrackingOptions tracking = untimed();
};

// The sequence's object (the cube unless given), tracked from `initial`.
Target cube_model(const Pose& initial, const Sequence& s = sequence()) {
  Target target;
  target.model = s.model;
  target.tracking.initial_cam_from_target = initial;
  return target;
}

struct Errors {
  int ok = 0;
  double worst_deg = 0, worst_mm = 0, mean_deg = 0, mean_mm = 0;
  double p90_deg = 0;  // over the frames with a pose
};

// Per frame of the last track(): posed, and the true model corners' mean image error (px) and
// the true centre's x (px).
// set_error_px: the same up to the model's symmetry (each true corner to the nearest estimated
// one: a cube found without a prior may be any of its symmetric poses).
struct FrameOutcome {
  bool ok = false;
  double error_px = 0, centre_x = 0, set_error_px = 0;
  bool searched = false, found_by_search = false, uncertain = false;
  // Posed from the texture points alone (the edges found no pose): uncertain by construction.
  bool texture_only = false;
  int ambiguous = 0, corrected = 0;
  double search_ms = 0;
};
std::vector<FrameOutcome> last_outcomes;

Errors track(const Target& target, const Sequence& s = sequence()) {
  last_outcomes.clear();
  track::ObjectTracker tracker(target.model, target.tracking, s.camera);
  track::TargetState state = tracker.initial_state();
  Errors e;
  std::vector<double> degs;
  for (int f = 0; f < kFrames; ++f) {
    std::vector<cv::Point2d> corners;
    if (target.tracking.use_points) corners = detect::detect_corners(s.gray[f]);
    const track::ObjectTrack t = tracker.track(state, corners, &s.gray[f]);
    FrameOutcome outcome;
    outcome.ok = t.status == track::TargetStatus::ok;
    outcome.searched = t.searched;
    outcome.uncertain = t.uncertain;
    outcome.texture_only = t.method == track::TrackMethod::texture_oi;
    outcome.ambiguous = t.ambiguous_edges;
    outcome.corrected = t.corrected_edges;
    outcome.found_by_search = t.found_by_search;
    outcome.search_ms = t.search_ms;
    const double n_points = static_cast<double>(target.model.points.size());
    for (const Vec3& p : target.model.points)
      outcome.centre_x += s.camera.project(s.truth[f] * p).x() / n_points;
    if (outcome.ok) {
      outcome.error_px = testing::corner_error_px(s, f, t.cam_from_target);
      outcome.set_error_px = testing::corner_error_px(s, f, t.cam_from_target, true);
    }
    if (std::getenv("ARTRACK_TEST_VERBOSE"))
      std::printf("frame %d ok %d err %.2f set %.2f centre %.0f searched %d found %d %.1f ms "
                  "(corners %d junctions %d bases %ld G %ld hyps %d%s) st %d pts %d rms %.2f cov %.2f "
                  "ambiguous %d corrected %d uncertain %d\n",
                  f, outcome.ok, outcome.error_px, outcome.set_error_px, outcome.centre_x,
                  t.searched, t.found_by_search, t.search_ms, t.search.corners,
                  t.search.junctions, t.search.bases, t.search.deformed_little, t.search.hypotheses,
                  t.search.exhausted ? " exhausted" : "", static_cast<int>(t.status), t.points,
                  t.rms_px, t.coverage, t.ambiguous_edges, t.corrected_edges, t.uncertain);
    last_outcomes.push_back(outcome);
    if (t.status != track::TargetStatus::ok) continue;
    ++e.ok;
    const double deg = rotation_error_rad(s.truth[f].rotation, t.cam_from_target.rotation) * 180 / M_PI;
    const double mm = 1000 * (s.truth[f].translation - t.cam_from_target.translation).norm();
    e.worst_deg = std::max(e.worst_deg, deg);
    e.worst_mm = std::max(e.worst_mm, mm);
    e.mean_deg += deg / kFrames;
    e.mean_mm += mm / kFrames;
    degs.push_back(deg);
  }
  if (!degs.empty()) {
    std::sort(degs.begin(), degs.end());
    e.p90_deg = degs[degs.size() * 9 / 10];
  }
  std::printf("[ measured ] %d/%d frames, rotation mean %.2f p90 %.2f worst %.2f deg, "
              "translation mean %.1f worst %.1f mm\n",
              e.ok, kFrames, e.mean_deg, e.p90_deg, e.worst_deg, e.mean_mm, e.worst_mm);
  return e;
}

// The first pose is off by 2 degrees and 4 mm (a hand-made initialisation).
Pose perturbed_first_pose() { return testing::perturbed_first_pose(sequence()); }

// Named tolerances. Measured over the 60 frames: outline edges mean 0.11, worst 0.44 deg and
// 0.4 mm; every visible edge mean 0.06, worst 0.15 deg and 0.6 mm.
constexpr double kOutlineWorstDeg = 0.8, kOutlineWorstMm = 1.5;
constexpr double kAllEdgesWorstDeg = 0.4, kAllEdgesWorstMm = 1.5;

// Edges only, from the perturbed first pose: every frame posed, within the tolerances.
void expect_tracked_by_edges(track::TrackingOptions::Edges edges, double worst_deg,
                             double worst_mm) {
  ASSERT_EQ(sequence().gray.size(), static_cast<size_t>(kFrames)) << "no OSMesa context";
  Target target = cube_model(perturbed_first_pose());
  target.tracking.use_points = false;
  target.tracking.edges = edges;
  const Errors e = track(target);
  EXPECT_EQ(e.ok, kFrames);
  EXPECT_LT(e.worst_deg, worst_deg);
  EXPECT_LT(e.worst_mm, worst_mm);
}

// Partial visibility and the return (issue: unlabeled objects, items 1 and 2): the cube slides
// out by the image's left edge and back. Outline edges alone: tracked while its centre is
// inside the image and until it is 20 px outside (half the cube and more out: the creases
// between the faces still in view carry the pose when fewer than four outline edges are left),
// within kBorderPx; not posed when most of it is out; never a pose more than kWrongPx off; found
// again by the whole-frame search when it is back in view (by frame kBackBy: its last corner
// re-enters the image at frame 40) and tracked to the end, as the same pose (of the cube's 24
// symmetric poses, the one closest to the last pose before the loss). Measured: posed through
// frame 28 (centre 21 px outside), 0.1-0.2 px; 29-31 not posed; 32 found again around the last
// pose, 33 lost (it moves 14 px a frame, with no velocity known); searched from 34, found at 40
// (0.03 px), tracked 0.03-0.25 px to 59; each search 10-22 ms.
TEST(ObjectTracker, StaysTrackedPartlyOutsideTheImageAndIsFoundAgainWhenBack) {
  constexpr double kBorderPx = 1.0, kWrongPx = 5.0;
  constexpr int kBackBy = 42;
  ASSERT_EQ(panned_sequence().gray.size(), static_cast<size_t>(kFrames)) << "no OSMesa context";
  Target target = cube_model(perturbed_first_pose());
  target.tracking.use_points = false;
  target.tracking.edges = track::TrackingOptions::Edges::outline;
  track(target, panned_sequence());
  ASSERT_EQ(last_outcomes.size(), static_cast<size_t>(kFrames));
  int searches = 0;
  for (int f = 0; f < kFrames; ++f) {
    const FrameOutcome& o = last_outcomes[static_cast<size_t>(f)];
    searches += o.searched;
    if (o.ok) {
      EXPECT_LT(o.error_px, kWrongPx) << "frame " << f << ": a wrong pose";
    }
    if ((f < 30 && o.centre_x > -15) || f >= kBackBy) {
      EXPECT_TRUE(o.ok) << "frame " << f << " (centre x " << o.centre_x << ")";
      EXPECT_LT(o.error_px, kBorderPx) << "frame " << f;
    }
    if (o.centre_x < -45) {
      EXPECT_FALSE(o.ok) << "frame " << f << ": mostly outside, posed";
    }
  }
  EXPECT_GT(searches, 0);
}

// Acquisition without a prior (item 1): no initial pose; the whole first frame is searched and
// the cube found, tracked from then on. A cube's pose is known only up to its 24 symmetries
// from the image (nothing tells its faces apart), so the error is measured to the nearest
// corner (set_error_px). Measured: found in frame 0 (0.02 px, 20 ms), all 60 frames within
// 0.33 px.
TEST(ObjectTracker, FindsTheCubeWithoutAnInitialPose) {
  constexpr double kSetErrorPx = 1.0;
  ASSERT_EQ(sequence().gray.size(), static_cast<size_t>(kFrames)) << "no OSMesa context";
  Target target = cube_model(perturbed_first_pose());
  target.tracking.initial_cam_from_target.reset();
  target.tracking.use_points = false;
  target.tracking.edges = track::TrackingOptions::Edges::outline;
  track(target);
  ASSERT_EQ(last_outcomes.size(), static_cast<size_t>(kFrames));
  EXPECT_TRUE(last_outcomes[0].found_by_search);
  for (int f = 0; f < kFrames; ++f) {
    const FrameOutcome& o = last_outcomes[static_cast<size_t>(f)];
    EXPECT_TRUE(o.ok) << "frame " << f;
    if (o.ok) {
      EXPECT_LT(o.set_error_px, kSetErrorPx) << "frame " << f;
    }
  }
}

// Occlusion (items 1 and 6): a board hides the cube for 30 frames (15-44) while it is moved
// 8 cm and turned 25 degrees; it reappears elsewhere. Not posed while hidden (the board's
// corners and edges give no confirmed hypothesis); found again by the search within
// kFoundWithin frames of reappearing and tracked to the end within kErrorPx, as the same pose
// up to the symmetry (the one closest to the pose before the loss: 25 degrees from the truth,
// while a cube's symmetric poses are 90 or more apart).
TEST(ObjectTracker, FindsAnOccludedCubeWhereItReappears) {
  constexpr int kFoundWithin = 2;
  constexpr double kErrorPx = 1.0, kWrongPx = 5.0;
  ASSERT_EQ(occluded_sequence().gray.size(), static_cast<size_t>(kFrames)) << "no OSMesa context";
  Target target = cube_model(perturbed_first_pose());
  target.tracking.use_points = false;
  target.tracking.edges = track::TrackingOptions::Edges::outline;
  track(target, occluded_sequence());
  ASSERT_EQ(last_outcomes.size(), static_cast<size_t>(kFrames));
  double worst_search_ms = 0;
  for (int f = 0; f < kFrames; ++f) {
    const FrameOutcome& o = last_outcomes[static_cast<size_t>(f)];
    worst_search_ms = std::max(worst_search_ms, o.search_ms);
    if (o.ok) {
      EXPECT_LT(o.error_px, kWrongPx) << "frame " << f << ": a wrong pose";
    }
    if (f >= kOccludedFrom && f <= kOccludedTo) {
      EXPECT_FALSE(o.ok) << "frame " << f << ": posed while hidden";
    }
    if (f < kOccludedFrom || f > kOccludedTo + kFoundWithin) {
      EXPECT_TRUE(o.ok) << "frame " << f;
      EXPECT_LT(o.error_px, kErrorPx) << "frame " << f;
    }
  }
  std::printf("[ measured ] worst search %.1f ms a frame\n", worst_search_ms);
}

TEST(ObjectTracker, FollowsARenderedPrintedCubeFromItsOutline) {
  expect_tracked_by_edges(track::TrackingOptions::Edges::outline, kOutlineWorstDeg,
                          kOutlineWorstMm);
}

// Every edge of the faces seen: the creases too, searched close to where the start pose puts
// them (the faces here are lit unequally, so the creases show).
TEST(ObjectTracker, FollowsTheRenderedCubeFromAllItsVisibleEdges) {
  expect_tracked_by_edges(track::TrackingOptions::Edges::all, kAllEdgesWorstDeg, kAllEdgesWorstMm);
}

// Edge-tracked poses carry their covariance (ObjectTracker::edge_covariance, core's
// edge_pose_covariance) through the pose stage into the row, as tags' do: every posed frame of
// the rendered orbit has a finite, positive definite 6x6 at a noise no lower than the floor.
TEST(ObjectTracker, EdgePosesCarryAFiniteCovariance) {
  const Sequence& s = sequence();
  if (s.gray.empty()) GTEST_SKIP() << "no OSMesa context";
  Target target = cube_model(testing::perturbed_first_pose(s));
  target.model.name = "cube";
  target.tracking.use_points = false;
  target.tracking.edges = track::TrackingOptions::Edges::outline;
  const std::vector<detect::TargetModel> models = {target.model};
  const std::vector<track::TrackingOptions> tracking = {target.tracking};
  track::PoseStage stage(models, tracking, s.camera);
  int posed = 0, with_covariance = 0;
  double ratio2 = 0;  // the true error over the predicted sigma, squared, summed (t_z)
  for (int f = 0; f < kFrames; ++f) {
    track::FrameDetections frame;
    frame.gray = s.gray[f];
    frame.time_s = f / 30.0;
    const auto rows = stage.process(frame);
    ASSERT_EQ(rows.size(), 1u);
    const track::TargetResult& r = rows[0];
    if (!r.ok()) continue;
    ++posed;
    if (!r.covariance.allFinite()) continue;
    ++with_covariance;
    EXPECT_GE(r.covariance_noise_px, track::kMinCovarianceNoisePx);
    EXPECT_LT((r.covariance - r.covariance.transpose()).norm(), 1e-12 * r.covariance.norm());
    EXPECT_GT(Eigen::LDLT<Mat6>(r.covariance).vectorD().minCoeff(), 0);
    const double e = r.cam_from_target.translation.z() - s.truth[f].translation.z();
    ratio2 += e * e / r.covariance(5, 5);
  }
  EXPECT_GE(posed, kFrames - 2);
  EXPECT_EQ(with_covariance, posed);
  if (with_covariance > 0)
    std::printf("edge covariance on the rendered orbit: %d of %d posed frames; RMS t_z error "
                "over predicted sigma %.2f\n",
                with_covariance, posed, std::sqrt(ratio2 / with_covariance));
}

// Corners alone (Shi-Tomasi + the POS-deformation match + OI) are less accurate than the
// outline: the print's seams meet the outline half-way along each edge, adding corners the
// deformation measure cannot tell from the cube's own. Measured: corners 60 of 60 frames posed
// (before the whole-frame search, 47: each loss was final), mean 0.33 deg; outline 0.11 deg.
TEST(ObjectTracker, OutlineEdgesBeatCornersAlone) {
  Target corners = cube_model(perturbed_first_pose());
  corners.tracking.gate_px = 14;
  const Errors c = track(corners);
  Target outline = corners;
  outline.tracking.use_points = false;
  outline.tracking.edges = track::TrackingOptions::Edges::outline;
  const Errors o = track(outline);
  EXPECT_LT(o.mean_deg, c.mean_deg);
  EXPECT_GE(o.ok, c.ok);
}

}  // namespace
}  // namespace artrack

namespace artrack {
namespace {

// A target described by its 3D lines (a tetrahedron's six edges, given as "lines", no faces):
// each frame the lines are found around the prediction and the pose comes from NLL's linear
// solution on them (Ansar & Daniilidis 2003 sec. 2.3; edge_pose "nll"), refined by OI with plane
// constraints. The six edges run in six directions, so NLL's kernel is one-dimensional (a cube's
// edges, in three parallel families, leave it four-dimensional: NLL then uses vanishing
// directions).
TEST(ObjectTracker, TracksALineTargetByNll) {
  const Camera camera = test_camera();
  std::string error;
  auto context = render::create_osmesa_context(640, 480, &error);
  ASSERT_TRUE(context) << error;
  render::Renderer renderer(*context, camera);
  const std::vector<Vec3> v = {{0, 0, 0}, {0.12, 0, 0}, {0.04, 0.11, 0}, {0.05, 0.04, 0.10}};
  const int faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}};
  const float shade[4] = {0.25f, 0.45f, 0.6f, 0.35f};
  detect::TargetModel model;
  model.kind = detect::TargetModel::Kind::corner_object;
  model.points = v;
  model.lines = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
  track::TrackingOptions tracking = untimed();
  tracking.use_points = false;
  tracking.edges = track::TrackingOptions::Edges::all;
  tracking.edge_pose = track::TrackingOptions::EdgePose::nll;
  const Vec3 centre(0.05, 0.04, 0.03);
  auto pose_at = [&](int f) {
    const double a = 1.35 + 0.01 * f;  // two faces in view throughout
    const Vec3 eye = centre + Vec3(0.45 * std::cos(a), 0.45 * std::sin(a), 0.2 - 0.001 * f);
    return look_at(eye, centre);
  };
  // Off by about 1.5 degrees and 4 mm, turned about the object (as the cube's first pose).
  tracking.initial_cam_from_target =
      Pose(rotation_from_rodrigues(Vec3(0.015, -0.02, 0.01)) * pose_at(0).rotation,
           pose_at(0).translation + Vec3(0.003, -0.002, 0.002));
  track::ObjectTracker tracker(model, tracking, camera, /*assumed_noise_px=*/0.3);
  track::TargetState state = tracker.initial_state();
  double worst_deg = 0, worst_mm = 0;
  int nll_used = 0, predicted = 0;
  for (int f = 0; f < 40; ++f) {
    const Pose truth = pose_at(f);
    renderer.begin_frame();
    // Front faces only (a convex solid: they do not overlap), each its own shade.
    for (int k = 0; k < 4; ++k) {
      const Vec3 a = truth * v[faces[k][0]], b = truth * v[faces[k][1]], c = truth * v[faces[k][2]];
      Vec3 n = (b - a).cross(c - a);
      const Vec3 inside = truth * ((v[0] + v[1] + v[2] + v[3]) / 4);
      if (n.dot(a - inside) < 0) n = -n;
      if (n.dot(a) >= 0) continue;  // turned away
      renderer.draw_polygon(truth, {v[faces[k][0]], v[faces[k][1]], v[faces[k][2]]},
                            {shade[k], shade[k], shade[k], 1});
    }
    cv::Mat frame(480, 640, CV_8UC3, cv::Scalar::all(200));
    render::composite(frame, renderer.finish());
    cv::Mat gray;
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    cv::GaussianBlur(gray, gray, cv::Size(0, 0), 0.7);
    const track::ObjectTrack t = tracker.track(state, {}, &gray);
    ASSERT_EQ(t.status, track::TargetStatus::ok) << "frame " << f;
    nll_used += t.method == track::TrackMethod::nll_oi;
    predicted += std::isfinite(t.predicted_error) && t.predicted_error > 0;
    worst_deg = std::max(worst_deg,
                         rotation_error_rad(truth.rotation, t.cam_from_target.rotation) * 180 / M_PI);
    worst_mm = std::max(worst_mm, 1000 * (truth.translation - t.cam_from_target.translation).norm());
  }
  std::printf("[ measured ] NLL on the lines in %d/40 frames, worst %.2f deg, %.2f mm\n", nll_used,
              worst_deg, worst_mm);
  constexpr double kWorstDeg = 0.5, kWorstMm = 1.5;  // measured: 0.15 deg, 0.36 mm
  EXPECT_EQ(nll_used, 40);
  EXPECT_EQ(predicted, 40);  // the six lines run in six directions: sec. 3.1 applies
  EXPECT_LT(worst_deg, kWorstDeg);
  EXPECT_LT(worst_mm, kWorstMm);
}

}  // namespace
}  // namespace artrack

namespace artrack {
namespace {

// How one tracking mode did on one sequence.
struct Tally {
  int posed = 0, uncertain = 0, wrong = 0, wrong_tracked = 0, good_tracked = 0;
  int false_alarms = 0;  // right poses (within kWrongPx) marked uncertain
  int ambiguous = 0;  // frames with an edge that had a rival line
  double worst_px = 0;
};
constexpr double kWrongPx = 5.0, kGoodPx = 2.0;

// Modes: outline edges, every visible edge, corners refined on the outline; each from the
// perturbed first pose, and outline edges without an initial pose (found by the search; the
// error then up to the model's symmetry).
enum class Mode { outline, all_edges, corners_outline, outline_no_prior };
const char* mode_name(Mode m) {
  switch (m) {
    case Mode::outline:
      return "outline";
    case Mode::all_edges:
      return "all edges";
    case Mode::corners_outline:
      return "corners+outline";
    case Mode::outline_no_prior:
      return "outline, no prior";
  }
  return "";
}

Tally tally(const Sequence& s, Mode mode) {
  Target target = cube_model(testing::perturbed_first_pose(s), s);
  target.tracking.use_points = mode == Mode::corners_outline;
  target.tracking.edges =
      mode == Mode::all_edges ? track::TrackingOptions::Edges::all : track::TrackingOptions::Edges::outline;
  if (mode == Mode::outline_no_prior) target.tracking.initial_cam_from_target.reset();
  track(target, s);
  Tally t;
  for (const FrameOutcome& o : last_outcomes) {
    if (!o.ok) continue;
    const double e = mode == Mode::outline_no_prior ? o.set_error_px : o.error_px;
    ++t.posed;
    t.uncertain += o.uncertain;
    t.ambiguous += o.ambiguous > 0;
    t.wrong += e > kWrongPx;
    t.wrong_tracked += e > kWrongPx && !o.uncertain;
    // A false alarm: a right edge pose the verdict left uncertain. A texture-only pose (a frame
    // the edges lost, carried on uncertain) was never the verdict's to vouch for.
    t.false_alarms += e <= kWrongPx && o.uncertain && !o.texture_only;
    t.good_tracked += e < kGoodPx && !o.uncertain;
    t.worst_px = std::max(t.worst_px, e);
  }
  std::printf("[ measured ] %-9s %-18s posed %2d uncertain %2d (right %d) wrong %2d "
              "wrong-tracked %d good-tracked %2d worst %.2f px\n",
              s.name.c_str(), mode_name(mode), t.posed, t.uncertain, t.false_alarms, t.wrong,
              t.wrong_tracked, t.good_tracked, t.worst_px);
  return t;
}

// No silent wrong poses (issue: unlabeled objects, item 3): on every rendered sequence, in
// every mode, no frame whose true mean corner error exceeds kWrongPx is reported tracked (it is
// lost, or posed as uncertain). The sequence with a parallel distractor (the cube on a plate 6 mm
// wider: each bottom edge has a plate edge 5-6 px beside it, a stronger step than the cube's
// own) is where it matters: the search locks the bottom edges onto the plate, the rival lines
// are found, and the choice of lines the rigid model fits is taken (between two it fits alike,
// the one whose polarity and contrast match the edges' last vouched-for look); where none fits,
// or nothing tells two apart, the pose is uncertain. Measured (outline / all edges /
// corners+outline / outline without a prior): on_plate good-tracked 53 / 56 / 57 / 36 of 60,
// uncertain 0 / 4 / 0 / 7, wrong 0 / 0 / 0 / 6 (every one uncertain), rivals found in most
// frames; the other six sequences (the seventh a face turning edge-on): nothing wrong, and at
// most 2 right frames uncertain (the beam, where the near end passes the camera; edge_on).
TEST(ObjectTracker, NeverReportsAWrongPoseAsTracked) {
  // Right poses (within kWrongPx) marked uncertain, on the sequences without a distractor.
  constexpr int kFalseAlarms = 2;
  for (const Sequence* s : {&sequence(), &panned_sequence(), &occluded_sequence(),
                            &plate_sequence(), &l_block_sequence(), &beam_sequence(),
                            &rendered(Scene::edge_on)}) {
    ASSERT_EQ(s->gray.size(), static_cast<size_t>(kFrames)) << "no OSMesa context";
    for (Mode mode : {Mode::outline, Mode::all_edges, Mode::corners_outline, Mode::outline_no_prior}) {
      const Tally t = tally(*s, mode);
      EXPECT_EQ(t.wrong_tracked, 0) << s->name << ", " << mode_name(mode);
      if (s != &plate_sequence()) {
        EXPECT_LE(t.false_alarms, kFalseAlarms) << s->name << ", " << mode_name(mode);
      }
    }
  }
  // The distractor is noticed (rivals in most frames) and resolved: nearly every frame tracked
  // within kGoodPx in each mode from the first pose.
  constexpr int kPlateGood = 50, kPlateAmbiguous = 30;
  for (Mode mode : {Mode::outline, Mode::all_edges, Mode::corners_outline}) {
    const Tally t = tally(plate_sequence(), mode);
    EXPECT_GE(t.good_tracked, kPlateGood) << mode_name(mode);
    if (mode == Mode::outline) {
      EXPECT_GE(t.ambiguous, kPlateAmbiguous);
    }
  }
}

// A concave object (item 6): the L-shaped block (a 12 cm plate with a 9 cm tower at one end)
// from a model with wound faces. From the perturbed first pose and without any (it has no
// rotational symmetry, so the search finds its one true pose): every frame tracked within
// kErrorPx. Measured: worst 0.21 px either way.
TEST(ObjectTracker, TracksAndFindsAnLShapedBlock) {
  constexpr double kErrorPx = 1.0;
  const Sequence& s = l_block_sequence();
  ASSERT_EQ(s.gray.size(), static_cast<size_t>(kFrames)) << "no OSMesa context";
  for (bool prior : {true, false}) {
    Target target = cube_model(testing::perturbed_first_pose(s), s);
    target.tracking.use_points = false;
    target.tracking.edges = track::TrackingOptions::Edges::outline;
    if (!prior) target.tracking.initial_cam_from_target.reset();
    track(target, s);
    for (int f = 0; f < kFrames; ++f) {
      const FrameOutcome& o = last_outcomes[static_cast<size_t>(f)];
      EXPECT_TRUE(o.ok && !o.uncertain) << "frame " << f << (prior ? "" : " (no prior)");
      if (o.ok) {
        EXPECT_LT(o.error_px, kErrorPx) << "frame " << f << (prior ? "" : " (no prior)");
      }
    }
  }
}

}  // namespace
}  // namespace artrack

namespace artrack {
namespace {

// The view frustum (item 2): a 60 cm beam the camera moves along, close beside it, its near end
// behind the camera: its long edges cross the near plane and run thousands of pixels out of the
// image. Their parts in front of the camera and in the image are searched and fitted (cut at
// the near plane, then at the image's border). From the first pose (a fifth of the others'
// perturbation: the beam is 4 cm from the camera there): tracked within kErrorPx on at least
// kTrackedFrames frames, never wrong. Measured: 57 of 60 (mean 0.06 px); frames 7-9 are lost,
// as the near end sweeps past the camera and fewer than four edges are found (the crease
// between the two dark faces is weak), and found again around the last pose at frame 10. Not
// found without a prior: no junction of it has its four corners in view.
TEST(ObjectTracker, FollowsABeamAcrossTheNearPlane) {
  constexpr double kErrorPx = 1.0;
  constexpr int kTrackedFrames = 55;
  const Sequence& s = beam_sequence();
  ASSERT_EQ(s.gray.size(), static_cast<size_t>(kFrames)) << "no OSMesa context";
  Target target = cube_model(testing::perturbed_first_pose(s), s);
  target.tracking.use_points = false;
  target.tracking.edges = track::TrackingOptions::Edges::outline;
  track(target, s);
  int good = 0;
  for (int f = 0; f < kFrames; ++f) {
    const FrameOutcome& o = last_outcomes[static_cast<size_t>(f)];
    good += o.ok && !o.uncertain && o.error_px < kErrorPx;
    if (o.ok) {
      EXPECT_LT(o.error_px, kWrongPx) << "frame " << f;
    }
  }
  EXPECT_GE(good, kTrackedFrames);
}

}  // namespace
}  // namespace artrack

namespace artrack {
namespace {

// The model's rotational symmetries, found from its junctions (object_acquisition.hpp): a cube
// has 24, a box with three different sides 4 (the half-turns about its axes, and none other),
// the L-shaped block 1 (the identity: its mirror image is not a rotation); each maps the model's
// points onto its points.
TEST(ObjectAcquirer, FindsTheRotationalSymmetriesOfAModel) {
  auto symmetries = [](const detect::TargetModel& m) {
    std::vector<Vec3> normals;
    for (const auto& f : m.faces) normals.push_back(detect::newell_normal(m.points, f).normalized());
    const track::ObjectGeometry g = track::object_geometry(m, normals);
    const Camera camera = test_camera();
    const track::ObjectAcquirer acquirer(g, camera, 0.26);
    for (const Pose& s : acquirer.symmetries())
      for (const Vec3& p : m.points) {
        const Vec3 q = s * p;
        double nearest = 1e300;
        for (const Vec3& r : m.points) nearest = std::min(nearest, (q - r).norm());
        EXPECT_LT(nearest, 1e-9);
      }
    return acquirer.symmetries().size();
  };
  EXPECT_EQ(symmetries(sequence().model), 24u);
  detect::TargetModel box = sequence().model;
  for (Vec3& p : box.points) p = Vec3(p.x() * 1.5, p.y() * 0.75, p.z());
  EXPECT_EQ(symmetries(box), 4u);
  EXPECT_EQ(symmetries(l_block_sequence().model), 1u);
}

// The leg search reads a one-byte-a-pixel direction mask before the exact edge test
// (GradientImage::direction_mask): its clear bits must never hide a point the exact test
// supports, or the search would find fewer legs than it did without it. Checked at seeded
// random points (pixel and sub-pixel) and normals of every direction over a rendered frame and
// its blank border; and the mask must pay for itself: most random samples are ruled out by it.
TEST(GradientImage, DirectionMaskNeverHidesAnEdgeTheExactTestFinds) {
  const Sequence& s = sequence();
  if (s.gray.empty()) GTEST_SKIP() << "no OSMesa context";
  const cv::Mat& frame = s.gray[10];
  for (const cv::Rect region : {cv::Rect(0, 0, frame.cols, frame.rows), cv::Rect(100, 80, 300, 200)}) {
    const track::GradientImage g(frame, region);
    constexpr double kMinStep = 5;
    const track::GradientImage::DirectionMask mask = g.direction_mask(kMinStep);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> x(-3, frame.cols + 3), y(-3, frame.rows + 3), a(0, 2 * M_PI);
    int supported = 0, hidden = 0, ruled_out = 0;
    constexpr int kTrials = 200000;
    for (int k = 0; k < kTrials; ++k) {
      const cv::Point2d p(x(rng), y(rng));
      const double angle = a(rng);
      const cv::Point2d n(std::cos(angle), std::sin(angle));
      const bool may = mask.may_support(p, track::GradientImage::direction_bin(n));
      ruled_out += !may;
      for (int reach = 0; reach <= track::GradientImage::kMaskReach; ++reach)
        if (g.supports(p, n, reach, kMinStep)) {
          ++supported;
          hidden += !may;
        }
    }
    EXPECT_GT(supported, 1000);  // the frame has edges enough for the check to mean something
    EXPECT_EQ(hidden, 0);
    if (region.width == frame.cols) {
      EXPECT_GT(ruled_out, kTrials / 2);
    }
  }
  // Every direction lands in a bin, opposite normals in the same one.
  for (int d = 0; d < 360; ++d) {
    const double angle = d * M_PI / 180;
    const cv::Point2d n(std::cos(angle), std::sin(angle));
    const int bin = track::GradientImage::direction_bin(n);
    EXPECT_GE(bin, 0);
    EXPECT_LT(bin, track::GradientImage::kMaskBins);
    EXPECT_EQ(bin, track::GradientImage::direction_bin(-n)) << d;
  }
}

}  // namespace
}  // namespace artrack
namespace artrack {
namespace {

// A face turning edge-on (the weakness FINDINGS names): the cube orbited at 1.4 degrees a frame
// through the view where one side face turns away and the opposite one towards the camera. The
// face turning towards it shows first as a sliver whose far edge is the image's outline; a
// tracker searching only the near edge (the outline of the faces seen) locks onto the far edge
// and slides off with the sliver. A narrow sliver's far edge is taken as the outline
// (object_acquisition.hpp, edge_role), so the track must follow the turn: no frame wrong and
// tracked, and at least kGood of 60 good and tracked in both modes (a few frames of slack).
TEST(ObjectTracker, FollowsAFaceTurningEdgeOn) {
  constexpr int kGood = 54;
  const Sequence& s = rendered(Scene::edge_on);
  ASSERT_EQ(s.gray.size(), static_cast<size_t>(kFrames)) << "no OSMesa context";
  for (Mode mode : {Mode::outline, Mode::corners_outline}) {
    const Tally t = tally(s, mode);
    EXPECT_EQ(t.wrong_tracked, 0) << mode_name(mode);
    EXPECT_GE(t.good_tracked, kGood) << mode_name(mode);
  }
}

}  // namespace
}  // namespace artrack

namespace artrack {
namespace {

// The verdict's score (ObjectTracker::pose_evidence; issue: a tracked state that means
// something). On every frame of the orbit, the true pose's confidence is at least
// kTrueConfidence; the same pose moved kOffPx sideways scores at most kOffConfidence (the
// outline edges along the shift still lie on their image edges: measured 0.53-0.61 where a
// third of the outline runs that way); and a frame without the object (the occluder's) gives the true
// pose no evidence. The border is not evidence: in pan_out, where part of the cube is outside
// the image, the true pose keeps its confidence, and in_view says how much of the outline is in
// the image.
TEST(ObjectTracker, EvidenceConfidenceSeparatesTheTruePoseFromPosesBesideIt) {
  constexpr double kTrueConfidence = 0.8, kOffConfidence = 0.7, kOffPx = 6;
  const Sequence& s = sequence();
  ASSERT_EQ(s.gray.size(), static_cast<size_t>(kFrames)) << "no OSMesa context";
  const Target target = cube_model(perturbed_first_pose());
  const track::ObjectTracker tracker(target.model, target.tracking, s.camera);
  for (int f = 0; f < kFrames; f += 3) {
    const Pose& truth = s.truth[static_cast<size_t>(f)];
    const auto at_truth = tracker.pose_evidence(s.gray[static_cast<size_t>(f)], truth);
    EXPECT_GE(at_truth.confidence, kTrueConfidence) << "frame " << f;
    EXPECT_NEAR(at_truth.in_view, 1.0, 1e-9);
    // Moved kOffPx sideways in the image (a translation parallel to the image plane).
    const Vec3 c = truth * Vec3(0, 0, 0.04);
    for (const Vec3& dir : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.7071, -0.7071, 0)}) {
      const Pose off(truth.rotation, truth.translation + dir * (kOffPx * c.z() / s.camera.fx));
      const auto beside = tracker.pose_evidence(s.gray[static_cast<size_t>(f)], off);
      EXPECT_LE(beside.confidence, kOffConfidence) << "frame " << f;
    }
  }
  const Sequence& hidden = occluded_sequence();
  ASSERT_EQ(hidden.gray.size(), static_cast<size_t>(kFrames));
  const auto none = tracker.pose_evidence(hidden.gray[kOccludedFrom + 5], hidden.truth[kOccludedFrom + 5]);
  EXPECT_LE(none.confidence, kOffConfidence);
  const Sequence& panned = panned_sequence();
  ASSERT_EQ(panned.gray.size(), static_cast<size_t>(kFrames));
  int partly_out = 0;
  for (int f = 0; f < kFrames; ++f) {
    const auto ev = tracker.pose_evidence(panned.gray[static_cast<size_t>(f)], panned.truth[static_cast<size_t>(f)]);
    if (ev.in_view < 0.4 || ev.in_view > 0.95) continue;
    ++partly_out;
    EXPECT_GE(ev.confidence, kTrueConfidence) << "frame " << f << ", " << ev.in_view << " in view";
  }
  EXPECT_GT(partly_out, 3);
}

// The whole-frame search keeps its budget in milliseconds (issue: a search budget, item 4): on
// seeded cluttered frames (hundreds of corners joined by straight edges, the worst case for the
// junction search) no searched frame takes more than kOvershoot times the budget, and the search
// says it ran out (exhausted). The budget is set well above the frame's fixed cost (corners and
// the gradient image), which a sanitizer multiplies.
TEST(ObjectTracker, TheWholeFrameSearchKeepsItsBudget) {
  // Under a sanitizer, run beside other tests on two cores, the wall clock also counts the waits
  // of a preempted thread: the bound there is twice the budget.
#if defined(__SANITIZE_ADDRESS__)
  constexpr double kBudgetMs = 80, kOvershoot = 2.0;
#else
  constexpr double kBudgetMs = 80, kOvershoot = 1.1;
#endif
  constexpr int kClutteredFrames = 4;
  Target target = cube_model(perturbed_first_pose());
  target.tracking.initial_cam_from_target.reset();
  target.tracking.use_points = false;
  target.tracking.edges = track::TrackingOptions::Edges::outline;
  target.tracking.search_budget_ms = kBudgetMs;
  const Camera camera = test_camera();
  track::ObjectTracker tracker(target.model, target.tracking, camera);
  tracker.prepare({640, 480});
  track::TargetState state = tracker.initial_state();
  std::mt19937 rng(23);
  int exhausted = 0;
  for (int f = 0; f < kClutteredFrames; ++f) {
    cv::Mat frame(480, 640, CV_8U, cv::Scalar(128));
    std::uniform_int_distribution<int> x(0, 639), y(0, 479), grey(0, 255), size(8, 60);
    for (int k = 0; k < 900; ++k) {
      const cv::Point a(x(rng), y(rng));
      const cv::Rect r(a, cv::Size(size(rng), size(rng)));
      if (k % 3 == 0) cv::line(frame, a, {x(rng), y(rng)}, grey(rng), 1 + k % 2);
      else cv::rectangle(frame, r, grey(rng), -1);
    }
    const track::ObjectTrack t = tracker.track(state, {}, &frame);
    ASSERT_TRUE(t.searched) << "frame " << f;
    EXPECT_LE(t.search_ms, kOvershoot * kBudgetMs) << "frame " << f;
    exhausted += t.search.exhausted;
  }
  EXPECT_GT(exhausted, 0) << "the clutter never filled the budget: the test shows nothing";
}


// One validation shape (bool is_valid(std::string* why)): each field out of range is refused
// with its own name, and a tracker built with such options refuses every frame as the solvers
// refuse theirs (invalid_input), rather than searching with a nonsense range.
TEST(TrackingOptions, EachInvalidFieldIsRefusedByName) {
  EXPECT_TRUE(track::TrackingOptions{}.is_valid());
  struct Case {
    const char* field;
    void (*spoil)(track::TrackingOptions&);
  };
  const Case cases[] = {
      {"gate_px", [](track::TrackingOptions& o) { o.gate_px = 0; }},
      {"max_rms_px", [](track::TrackingOptions& o) { o.max_rms_px = std::nan(""); }},
      {"edge_range_px", [](track::TrackingOptions& o) { o.edge_range_px = -1; }},
      {"face_appear_deg", [](track::TrackingOptions& o) { o.face_appear_deg = 95; }},
      {"face_disappear_deg", [](track::TrackingOptions& o) { o.face_disappear_deg = 60; }},
      {"facing", [](track::TrackingOptions& o) { o.facing = Vec3::Zero(); }},
      {"point_noise_px", [](track::TrackingOptions& o) { o.point_noise_px = INFINITY; }},
      {"search_budget_ms", [](track::TrackingOptions& o) { o.search_budget_ms = -5; }},
      {"search_max_bases", [](track::TrackingOptions& o) { o.search_max_bases = 0; }},
      {"min_confidence", [](track::TrackingOptions& o) { o.min_confidence = 1.5; }},
      {"acquire", [](track::TrackingOptions& o) { o.acquire = false; }},  // and no first pose
      {"use_points", [](track::TrackingOptions& o) { o.use_points = false; }},  // and no edges
  };
  detect::TargetModel model;
  model.kind = detect::TargetModel::Kind::corner_object;
  model.points = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}, {0.1, 0.1, 0.05}};
  const Camera camera{600, 600, 320, 240};
  for (const Case& c : cases) {
    track::TrackingOptions o;
    c.spoil(o);
    std::string why;
    EXPECT_FALSE(o.is_valid(&why)) << c.field;
    EXPECT_EQ(why.rfind(c.field, 0), 0u) << why;
    track::ObjectTracker tracker(model, o, camera);
    track::TargetState state = tracker.initial_state();
    EXPECT_EQ(tracker.track(state, {{10, 10}, {50, 10}, {10, 50}, {30, 30}, {60, 60}}, nullptr).status,
              track::TargetStatus::invalid_input)
        << c.field;
  }
}

TEST(AcquisitionOptions, EachInvalidFieldIsRefusedByName) {
  EXPECT_TRUE(track::AcquisitionOptions{}.is_valid());
  struct Case {
    const char* field;
    void (*spoil)(track::AcquisitionOptions&);
  };
  const Case cases[] = {
      {"max_corners", [](track::AcquisitionOptions& o) { o.max_corners = 3; }},
      {"max_bases", [](track::AcquisitionOptions& o) { o.max_bases = 0; }},
      {"max_deformation", [](track::AcquisitionOptions& o) { o.max_deformation = 0; }},
      {"min_support", [](track::AcquisitionOptions& o) { o.min_support = 1.1; }},
      {"min_size_px", [](track::AcquisitionOptions& o) { o.min_size_px = -1; }},
      {"min_leg_px", [](track::AcquisitionOptions& o) { o.min_leg_px = std::nan(""); }},
      {"max_legs", [](track::AcquisitionOptions& o) { o.max_legs = 0; }},
      {"min_step", [](track::AcquisitionOptions& o) { o.min_step = -2; }},
  };
  for (const Case& c : cases) {
    track::AcquisitionOptions o;
    c.spoil(o);
    std::string why;
    EXPECT_FALSE(o.is_valid(&why)) << c.field;
    EXPECT_EQ(why.rfind(std::string(c.field) + " must be ", 0), 0u) << why;
    EXPECT_NE(why.find("(got "), std::string::npos) << why;
  }
}

}  // namespace
}  // namespace artrack
