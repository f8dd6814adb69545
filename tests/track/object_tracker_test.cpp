// The corner_object tracker (app/object_tracker.hpp) on a rendered sequence with known poses: a
// cube printed like ViSP's puzzle cube (each face split in four shades, so the faces carry
// straight seams parallel to the edges, half a cube away), over a cluttered background,
// rendered by our GL renderer (real OSMesa) and composited. The camera circles and approaches
// the cube; the tracker starts from a perturbed first pose.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <random>

#include "artrack/core/metrics.hpp"
#include "artrack/core/synthetic.hpp"
#include "artrack/detect/chessboard.hpp"
#include "artrack/render/composite.hpp"
#include "artrack/render/gl_context.hpp"
#include "artrack/render/renderer.hpp"
#include "artrack/track/object_tracker.hpp"

namespace artrack {
namespace {

constexpr double kCube = 0.08;
constexpr int kFrames = 60;

struct Sequence {
  Camera camera;
  std::vector<cv::Mat> gray;
  std::vector<Pose> truth;  // cam_from_cube
};

using synthetic::look_at;

// The camera of both rendered sequences.
Camera test_camera() {
  Camera camera;
  camera.fx = camera.fy = 600;
  camera.cx = 319.5;
  camera.cy = 239.5;
  return camera;
}

// The sequences' variants. pan_out: the camera also pans about its own y axis, up to 0.55 rad
// at frame 30 and back, so that the cube slides out of the image by its left edge (its centre
// 50 px outside at frame 30) and comes back into full view. occluded: from frame 15 to 44 a
// board in front of the camera hides the cube (kOccludedFrom, kOccludedTo), and meanwhile the
// cube is moved (8 cm right, 3 cm down, turned 25 degrees about its vertical axis): it
// reappears elsewhere.
enum class Variant { orbit, pan_out, occluded };
constexpr int kOccludedFrom = 15, kOccludedTo = 44;
Sequence make_sequence(Variant variant) {
  const bool pan_out = variant == Variant::pan_out;
  {
    Sequence seq;
    seq.camera = test_camera();
    std::string error;
    auto context = render::create_osmesa_context(640, 480, &error);
    if (!context) return seq;
    render::Renderer renderer(*context, seq.camera);
    // Each face: four shades and a disc, dimmed by its own factor (the light falls on the
    // faces unequally, so creases show, as on a lit object).
    const double light[6] = {1.0, 0.62, 0.85, 0.74, 0.93, 0.55};
    std::vector<int> textures;
    for (double l : light) {
      cv::Mat face(256, 256, CV_8UC3);
      const int shades[4] = {150, 95, 120, 75};
      for (int q = 0; q < 4; ++q)
        face(cv::Rect((q % 2) * 128, (q / 2) * 128, 128, 128)).setTo(cv::Scalar::all(shades[q] * l));
      cv::circle(face, {90, 170}, 40, cv::Scalar::all(200 * l), -1);  // printed texture
      textures.push_back(renderer.add_texture(face));
    }
    const double h = kCube / 2;
    const Vec3 c[8] = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0},
                       {-h, -h, kCube}, {h, -h, kCube}, {h, h, kCube}, {-h, h, kCube}};
    const int quads[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4},
                             {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
    std::mt19937 rng(5);
    cv::Mat background(480, 640, CV_8UC3, cv::Scalar::all(205));
    for (int k = 0; k < 12; ++k) {  // clutter: rectangles of other greys, off the cube's path
      std::uniform_int_distribution<int> x(0, 600), y(0, 440), g(140, 240);
      const cv::Rect r(x(rng), y(rng), 40, 30);
      if ((r & cv::Rect(170, 90, 300, 300)).empty())
        cv::rectangle(background, r, cv::Scalar::all(g(rng)), -1);
    }
    for (int f = 0; f < kFrames; ++f) {
      // Around the cube (0.35 degrees a frame), lower and closer, rolling (0.5 degrees a frame):
      // the same three faces stay in view, each within 65 degrees of the line of sight (see
      // the README for what happens when a face turns edge-on).
      const double a = 0.6 + 0.006 * f;
      const double r = 0.50 - 0.002 * f;
      const Vec3 eye(r * std::cos(a), r * std::sin(a), 0.34 - 0.0015 * f);
      const Pose roll(rotation_from_rodrigues(Vec3(0, 0, 0.0087 * f)), Vec3::Zero());
      Pose cam_from_cube = roll * look_at(eye, Vec3(0, 0, kCube / 2));
      if (pan_out) {
        const double t = f < 30 ? f / 30.0 : (60 - f) / 30.0;
        cam_from_cube =
            Pose(rotation_from_rodrigues(Vec3(0, -0.55 * t, 0)), Vec3::Zero()) * cam_from_cube;
      }
      if (variant == Variant::occluded && f > kOccludedTo)
        cam_from_cube = Pose(Mat3::Identity(), Vec3(0.08, 0.03, 0)) * cam_from_cube *
                        Pose(rotation_from_rodrigues(Vec3(0, 0, 0.44)), Vec3::Zero());
      renderer.begin_frame();
      const bool hidden = variant == Variant::occluded && f >= kOccludedFrom && f <= kOccludedTo;
      for (int q = 0; q < 6 && !hidden; ++q)
        renderer.draw_textured_quad(
            cam_from_cube, {c[quads[q][0]], c[quads[q][1]], c[quads[q][2]], c[quads[q][3]]},
            textures[q], 1.0f);
      if (hidden)  // the board: a flat grey panel 20 cm in front of the camera
        renderer.draw_polygon(Pose{}, {{-0.09, -0.07, 0.2}, {0.09, -0.07, 0.2}, {0.09, 0.07, 0.2},
                                       {-0.09, 0.07, 0.2}},
                              {0.45f, 0.42f, 0.40f, 1.0f});
      cv::Mat frame = background.clone();
      render::composite(frame, renderer.finish());
      cv::Mat gray;
      cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
      cv::GaussianBlur(gray, gray, cv::Size(0, 0), 0.7);  // a lens
      seq.gray.push_back(gray);
      seq.truth.push_back(cam_from_cube);
    }
    return seq;
  }
}

const Sequence& sequence() {
  static const Sequence s = make_sequence(Variant::orbit);
  return s;
}
const Sequence& panned_sequence() {
  static const Sequence s = make_sequence(Variant::pan_out);
  return s;
}
const Sequence& occluded_sequence() {
  static const Sequence s = make_sequence(Variant::occluded);
  return s;
}

// A tracked object: its model and how it is tracked.
struct Target {
  detect::TargetModel model;
  track::TrackingOptions tracking;
};

Target cube_model(const Pose& initial) {
  Target target;
  detect::TargetModel& m = target.model;
  m.name = "cube";
  m.kind = detect::TargetModel::Kind::corner_object;
  const double h = kCube / 2;
  m.points = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0},
              {-h, -h, kCube}, {h, -h, kCube}, {h, h, kCube}, {-h, h, kCube}};
  m.faces = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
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
  bool searched = false, found_by_search = false;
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
    outcome.found_by_search = t.found_by_search;
    outcome.search_ms = t.search_ms;
    const double n_points = static_cast<double>(target.model.points.size());
    for (const Vec3& p : target.model.points) {
      const Vec2 truth = s.camera.project(s.truth[f] * p);
      outcome.centre_x += truth.x() / n_points;
      if (outcome.ok) {
        outcome.error_px += (truth - s.camera.project(t.cam_from_target * p)).norm() / n_points;
        double nearest = 1e300;
        for (const Vec3& q : target.model.points)
          nearest = std::min(nearest, (truth - s.camera.project(t.cam_from_target * q)).norm());
        outcome.set_error_px += nearest / n_points;
      }
    }
    if (std::getenv("ARTRACK_TEST_VERBOSE"))
      std::printf("frame %d ok %d err %.2f set %.2f centre %.0f searched %d found %d %.1f ms "
                  "(corners %d junctions %d bases %ld G %ld hyps %d%s) st %d pts %d rms %.2f cov %.2f\n",
                  f, outcome.ok, outcome.error_px, outcome.set_error_px, outcome.centre_x,
                  t.searched, t.found_by_search, t.search_ms, t.search.corners,
                  t.search.junctions, t.search.bases, t.search.deformed_little, t.search.hypotheses,
                  t.search.exhausted ? " exhausted" : "", static_cast<int>(t.status), t.points,
                  t.rms_px, t.coverage);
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
Pose perturbed_first_pose() {
  const Pose& t = sequence().truth[0];
  return Pose(rotation_from_rodrigues(Vec3(0.02, -0.025, 0.01)) * t.rotation,
              t.translation + Vec3(0.003, -0.002, 0.002));
}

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

// Corners alone (Shi-Tomasi + the POS-deformation match + OI) are far less accurate than the
// outline (measured: 47 of 60 frames accepted, mean 13 deg): the print's seams meet the
// outline half-way along each edge, adding corners the deformation measure cannot tell from
// the cube's own.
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
// solution on them (paper 000 sec. 2.3; edge_pose "nll"), refined by OI with plane constraints.
// The six edges run in six directions, so NLL's kernel is one-dimensional (a cube's edges, in
// three parallel families, leave it four-dimensional: NLL then uses vanishing directions).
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
  track::TrackingOptions tracking;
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
