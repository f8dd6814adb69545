#include "artrack/track/object_tracker.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <utility>

#include "artrack/core/correspondence.hpp"
#include "artrack/core/metrics.hpp"
#include "artrack/core/nll.hpp"
#include "artrack/detect/chessboard.hpp"
#include "artrack/detect/model_file.hpp"

namespace artrack::track {

namespace {

// The largest change accepted from the predicted pose (a motion gate): 15 degrees, and 10 % of
// the distance.
constexpr double kMaxFrameRotationRad = 0.26;
constexpr double kMaxFrameTranslationShare = 0.10;
// Edges shorter than this in the image are not searched (too few samples to fit a line).
constexpr double kMinEdgeLengthPx = 20;
// Observed edges needed for a pose from lines (as NLL: four).
constexpr int kMinEdges = 4;
// Search passes: the full range from the start pose, then a narrower one from the refined pose.
constexpr double kSecondPassShare = 0.5;
// An observed edge whose points lie further than this (RMS, pixels) from the fitted pose's
// projected edge is taken for a wrong observation and dropped.
constexpr double kEdgeOutlierPx = 1.5;
// NLL's own solution is tried when the fit from the prediction leaves more than this (RMS
// pixels), and replaces it when its residual is kLinearBetterShare of it or less.
constexpr double kTryLinearAbovePx = 0.8;
constexpr double kLinearBetterShare = 0.95;
// Lines NLL's pose is taken from when tracking by NLL: with four (two directions seen twice
// each on a cube) the vanishing directions rest on two lines apiece and drift (on ViSP's cube
// the track slides off within a few frames).
constexpr size_t kNllMinLines = 5;
// OI with plane constraints converges more slowly than with lines of sight (nll.cpp).
constexpr int kEdgeOiMaxIterations = 150;
// Of two edge poses, the later start replaces the earlier only with this much more coverage.
constexpr double kCoverageMargin = 0.02;
// Search range of a crease (an edge between two faces seen), pixels.
constexpr double kCreaseRangePx = 3.5;
// Beyond the search range, around the projected object, in the smoothed region (pixels).
constexpr double kRegionMarginPx = 12;

// The whole-frame search: corners taken from the frame, hypotheses refined on the image, the
// share of the refined pose's visible edge samples that must lie on image edges for it to be
// taken, and "about as well supported" (of the best's supported samples).
constexpr int kSearchCorners = 250;
constexpr int kRefinedHypotheses = 4;
// The whole-frame search's share of its budget (the rest confirms its best hypotheses).
constexpr double kSearchShare = 0.7;
// The range of the second attempt at following, as a multiple of the first's.
constexpr double kWideRange = 3;
// Before any confirmation has been timed, one is taken to cost this share of the budget.
constexpr double kFirstConfirmationShare = 0.15;
// Confirmed hypotheses explaining at least this share of the best's outline are near it.
constexpr double kNearBestExplained = 0.9;
constexpr double kConfirmSupport = 0.75;
constexpr double kConfirmInView = 0.7;
constexpr double kMaxOverrun = 0.15;
// Rival edges: at least this far (pixels) from an observed edge's line, with this share of its
// inliers.
constexpr double kRivalGapPx = 2.0;
constexpr double kRivalShare = 0.6;
// A rival's line is fitted within this of the offset the scan found.
constexpr double kRivalFitRangePx = 2;
// At most this many choices of lines are refitted (3^n for n ambiguous edges with a rival either
// side); the second-best choice of lines
// must leave its worst edge kRivalResidualRatio times as far from its line as the best's (not
// below kRivalFloorPx).
constexpr size_t kMaxRivalChoices = 81;
constexpr double kRivalResidualRatio = 2.0;
constexpr double kRivalFloorPx = 0.3;
// Texture points (texture_points.hpp): an edge pose agrees with the texture when this share of
// the texture pose's inliers lies within kTextureAgreePx of it.
constexpr double kTextureAgreeShare = 0.8;
constexpr double kTextureAgreePx = 2.0;
// The texture is used only in a track the edges vouched for in this many frames in a row.
// Development seeds 3000-3099 (`object_bench --untimed`), no first pose, right / wrong and
// tracked: edges alone 78 / 12; texture from the first vouched frame 77 / 33; after three 78 / 12.
constexpr int kTextureAnchorRun = 3;
// A keyframe's object lies at least this far inside the image (ORB's descriptor patch is 31 px).
constexpr double kKeyframeMarginPx = 16;
// A choice of lines fits when its residual is within this (pixels); at most kMaxLeftOut
// ambiguous edges are left out of a choice.
constexpr double kConsistentFitPx = 0.6;
constexpr int kMaxLeftOut = 2;
// Of two choices the model fits equally, the edges' remembered look must favour one by this
// much (a polarity mismatch counts 1, a contrast ratio r counts |ln r|).
constexpr double kMemoryMargin = 0.5;
// Of rival readings, the best must explain this share more outline than any other
// (ObjectAcquirer::Evidence::explained) to be taken.
constexpr double kExplainedMargin = 0.15;
// Of rival readings of the edges, the best's confidence must exceed every other's by this to be
// taken on the evidence (ObjectAcquirer::Evidence::confidence; a share of the outline, so rival
// poses whose outlines differ in length compare fairly).
constexpr double kConfidenceMargin = 0.1;
// Two poses that place the model's points within this of each other (mean, pixels) are one.
constexpr double kSamePlacePx = 3;
// A pose is vouched for on at least this many observable outline samples, and with this share
// of its visible edges' samples on image edges (object_acquisition.hpp's support).
constexpr int kMinSupportSamples = 20;
constexpr double kMinEdgeSupport = 0.7;
constexpr double kNearZ = kNearPlaneZ;
// The residual of an observed edge that is wholly behind the near plane at a pose (dropped).
constexpr double kBehindPx = 1e6;
// The edge range without a velocity, as a multiple of edge_range_px.
constexpr double kNoVelocityRange = 2.0;
constexpr double kNearBestSupport = 0.9;
// Blob models: the frame's points searched by the correspondence search (its time is the
// budget's, TrackingOptions::search_budget_ms): at most core's limit, the strongest first.
constexpr size_t kMaxSearchPoints = kMaxMatchImagePoints;
// A spot fit whose residual exceeds this many times TrackingOptions::point_noise_px is uncertain.
constexpr double kSpotResidualNoises = 3;
// A track whose spots were told apart at most this many frames ago still chooses among the
// readings of the whole-frame search by that frame's pose.
constexpr int kVouchedMisses = 5;
// The least budget a search is given after a relocalization spent the rest (wall clock).
constexpr double kMinLeftMs = 0.5;
// The frame size the search budget is stated for.
constexpr double kBudgetPixels = 640.0 * 480.0;

// Liang-Barsky: the segment a-b cut to the image (less a pixel at each side); false when none
// of it is inside.
bool clip_to_image(cv::Size size, Vec2* a, Vec2* b) {
  const double lo_x = 1, lo_y = 1, hi_x = size.width - 2.0, hi_y = size.height - 2.0;
  const Vec2 d = *b - *a;
  double t0 = 0, t1 = 1;
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {a->x() - lo_x, hi_x - a->x(), a->y() - lo_y, hi_y - a->y()};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0)
      t0 = std::max(t0, t);
    else
      t1 = std::min(t1, t);
    if (t0 > t1) return false;
  }
  const Vec2 start = *a;
  *a = start + t0 * d;
  *b = start + t1 * d;
  return true;
}

cv::Point2d to_cv(const Vec2& v) { return {v.x(), v.y()}; }

double point_line_distance(cv::Point2d p, cv::Point2d a, cv::Point2d b) {
  const cv::Point2d ab = b - a, ap = p - a;
  const double len = std::hypot(ab.x, ab.y);
  return len > 0 ? std::abs(ab.x * ap.y - ab.y * ap.x) / len : std::hypot(ap.x, ap.y);
}

}  // namespace

ObjectTracker::ObjectTracker(const detect::TargetModel& model, const TrackingOptions& tracking,
                             const Camera& camera, double assumed_noise_px)
    : model_(model),
      tracking_(tracking),
      camera_(camera),
      assumed_noise_px_(assumed_noise_px),
      appear_cos_(std::cos(tracking.face_appear_deg * M_PI / 180)),
      disappear_cos_(std::cos(tracking.face_disappear_deg * M_PI / 180)) {
  for (const Vec3& p : model.points) centre_ += p / static_cast<double>(model.points.size());
  std::map<std::pair<int, int>, int> index;
  for (size_t f = 0; f < model.faces.size(); ++f) {
    const auto& face = model.faces[f];
    const Vec3& a = model.points[face[0]];
    // Newell's normal: the winding's right-hand normal, also for a non-convex (L-shaped) face.
    Vec3 normal = detect::newell_normal(model.points, face).normalized();
    // A model file's winding says which side is out; a scene's own faces have no stated
    // winding, and are turned away from the centroid (right for convex objects).
    if (!model.faces_wound && normal.dot(a - centre_) < 0) normal = -normal;
    face_normals_.push_back(normal);
    if (tracking.edges == TrackingOptions::Edges::none) continue;
    for (size_t k = 0; k < face.size(); ++k) {
      const int i = face[k], j = face[(k + 1) % face.size()];
      const auto key = std::minmax(i, j);
      auto it = index.find(key);
      if (it == index.end()) {
        it = index.emplace(key, static_cast<int>(edges_.size())).first;
        edges_.push_back({key.first, key.second, {}});
      }
      edges_[it->second].faces.push_back(static_cast<int>(f));
    }
  }
  for (const auto& line : model.lines) {
    const auto key = std::minmax(line[0], line[1]);
    if (!index.count(key)) {
      index.emplace(key, static_cast<int>(edges_.size()));
      edges_.push_back({key.first, key.second, {}});
    }
  }
  // The whole-frame search looks for every edge of the model, whichever are tracked.
  geometry_ = object_geometry(model, face_normals_);
  acquirer_.emplace(geometry_, camera_, disappear_cos_);
}

TargetState ObjectTracker::initial_state() const {
  TargetState state;
  state.last = tracking_.initial_cam_from_target;
  state.vouched = state.assignment_known = state.last.has_value();
  state.vouched_pose = state.last;
  state.started = true;
  return state;
}

// Taken at the model's centre, not its origin: an object's origin may lie at a corner, and
// that corner right by the camera (a beam the camera moves along), where a share of its tiny
// distance is no motion at all.
bool ObjectTracker::within_motion_gate(const Pose& last, const Pose& pose) const {
  const Vec3 before = last * centre_, now = pose * centre_;
  return rotation_error_rad(last.rotation, pose.rotation) <= kMaxFrameRotationRad &&
         (before - now).norm() <= kMaxFrameTranslationShare * before.norm();
}

ObjectTrack ObjectTracker::track(TargetState& state, const std::vector<cv::Point2d>& points_px,
                                 const cv::Mat* gray) {
  if (!state.started) {
    state.last = tracking_.initial_cam_from_target;
    state.vouched = state.assignment_known = state.last.has_value();
    state.vouched_pose = state.last;
    state.started = true;
  }
  // Time spent finding image evidence (corners, the edge image, the moving-edge search):
  // detection, although it runs here, around the prediction.
  DetectionClock detection;
  ObjectTrack result;
  // The texture points followed into this frame, and the pose they give from the prediction.
  std::vector<TexturePoint> followed;
  TexturePose texture;
  if (uses_texture() && gray != nullptr && !gray->empty() && state.last &&
      !state.texture.points.empty()) {
    detection.run([&] { followed = follow_texture(state.texture, *gray); });
    // Points on a face the prediction turns beyond face_appear_deg are dropped: its print is
    // foreshortened away and LK slides on what is left.
    const Pose prediction = state.predict();
    const std::vector<bool> seen = faces_seen(prediction, {});  // face_appear_deg, no hysteresis
    std::erase_if(followed, [&](const TexturePoint& p) {
      return p.face < 0 || static_cast<size_t>(p.face) >= seen.size() || !seen[static_cast<size_t>(p.face)];
    });
    texture = pose_from_texture(followed, prediction, camera_);
    // A continuation of a track the edges have held only: not before they vouched for
    // kTextureAnchorRun frames in a row (a pose the search found on a look-alike, vouched for
    // once, is then not held there by its own texture), and not a pose that jumps from the last.
    if (texture.ok && (state.texture.edge_vouched_run < kTextureAnchorRun ||
                       !within_motion_gate(*state.last, texture.pose)))
      texture.ok = false;
  }
  if (state.last) result = follow(state, points_px, gray, detection, followed, texture);
  // A frame the track lost, of a track that had a keyframe: the object found again from the
  // keyframe's print (keyframe.hpp), then followed from that pose as from a first pose (its
  // edges, their rivals, the verdict), before the whole-frame search. Taken only where the
  // verdict vouches for it; it then starts a new track, as the search's pose does. Not tried on
  // uncertain frames: on the development seeds 1-40 that gave 3 right frames and 2 wrong ones
  // more, for an ORB pass on every uncertain frame.
  double reloc_ms = -1;
  if (tracking_.relocalize && uses_texture() && gray != nullptr && !gray->empty() &&
      state.keyframe.valid() && result.status != TargetStatus::ok) {
    const auto t0 = std::chrono::steady_clock::now();
    Relocalization found;
    const TextureFaces faces{&model_.points, &model_.faces, &face_normals_};
    detection.run([&] { found = relocalize(state.keyframe, *gray, faces, camera_); });
    if (found.ok) {
      TargetState from = state;
      from.last = found.pose;
      from.before.reset();
      from.faces_seen.clear();
      ObjectTrack t = follow(from, points_px, gray, detection, {}, TexturePose{});
      if (t.status == TargetStatus::ok && !t.uncertain) {
        t.relocalized = t.found_by_search = true;
        t.reloc_matches = found.matches;
        t.reloc_inliers = found.inliers;
        result = std::move(t);
      }
    }
    reloc_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  // The whole-frame search, timed.
  auto search = [&] {
    const auto t0 = std::chrono::steady_clock::now();
    ObjectTrack found =
        acquire(state, &state.search_cursor, points_px, gray, detection, std::max(0.0, reloc_ms));
    found.search_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return found;
  };
  // The whole frame is searched when there is nothing to follow (no initial pose, or the
  // object has not been found yet), and after a loss: from the second frame missed in a row
  // (the first is left to the search around the last pose, which finds a briefly lost object
  // again at no cost, when the track has a velocity).
  // A track just started (no velocity yet) is searched for at once when it is not followed:
  // the object may move further in a frame than the search around the last pose reaches.
  if (result.status != TargetStatus::ok && tracking_.acquire &&
      (!state.last || state.missed >= 1 || !state.before)) {
    ObjectTrack found = search();
    if (found.status == TargetStatus::ok || found.searched) result = std::move(found);
  }
  // The relocalization is a search of the frame too: its time counts in the search's.
  if (reloc_ms >= 0) {
    result.searched = true;
    result.search_ms += reloc_ms;
  }
  // A constellation of spots followed from a pose nothing vouched for (a search that could not
  // tell its readings apart) may follow the wrong reading, and the gates then keep it: until the
  // whole-frame search gives a reading it can vouch for, the track stays uncertain.
  const bool spots = model_.detector != detect::TargetModel::PointDetector::corners;
  // The same holds for an edge-tracked object whose search found two readings that explain the
  // image alike (a cube and a look-alike box beside it).
  if (tracking_.acquire && result.status == TargetStatus::ok && !result.found_by_search &&
      !state.assignment_known) {
    ObjectTrack found = search();
    if (found.status == TargetStatus::ok && !found.uncertain)
      result = std::move(found);
    else
      result.uncertain = result.assignment_open = true;
  }
  if (result.status == TargetStatus::ok && assumed_noise_px_ > 0 && result.edges.size() >= 5) {
    std::vector<ObjectLine> object;
    std::vector<ImageLine> lines;
    for (size_t k = 0; k < result.edges.size(); ++k) {
      const Edge& e = edges_[result.edge_ids[k]];
      object.push_back({model_.points[e.a], model_.points[e.b]});
      lines.push_back({camera_.normalized_from_pixel(Vec2(result.edges[k].a.x, result.edges[k].a.y)),
                       camera_.normalized_from_pixel(Vec2(result.edges[k].b.x, result.edges[k].b.y))});
    }
    const NllSensitivity s =
        nll_sensitivity(object, lines, camera_.normalized_length(assumed_noise_px_), 2.0);
    if (s.ok) result.predicted_error = s.predicted;
  }
  if (result.status == TargetStatus::ok) {
    // A pose found by the search starts a new track: no velocity from before the loss (it
    // continues the last frame's only when that frame had a pose close to it).
    if (result.found_by_search &&
        (state.missed > 0 || !state.last || !within_motion_gate(*state.last, result.cam_from_target))) {
      state.last.reset();
      state.before.reset();
      state.faces_seen.clear();
    }
    state.faces_seen = faces_seen(result.cam_from_target, state.faces_seen);
    state.accept(result.cam_from_target);
    state.vouched = !result.uncertain;
    state.assignment_known = !result.assignment_open;
    if (spots && !result.uncertain) {
      state.vouched_pose = result.cam_from_target;
      state.since_vouched = 0;
    }
    state.missed = 0;
    // The edges' look, from frames the image vouches for (a new track starts with none).
    if (result.found_by_search) {
      state.edge_polarity.clear();
      state.edge_strength.clear();
    }
    if (!result.uncertain) {
      state.edge_polarity.resize(edges_.size(), 0);
      state.edge_strength.resize(edges_.size(), 0.0);
      for (size_t k = 0; k < result.edges.size(); ++k) {
        const size_t id = static_cast<size_t>(result.edge_ids[k]);
        state.edge_polarity[id] = result.edges[k].polarity;
        state.edge_strength[id] = result.edges[k].strength;
      }
    }
  } else {
    state.miss();  // after a lost frame: predict from the last pose alone
    ++state.missed;
  }
  if (!(result.status == TargetStatus::ok && !result.uncertain)) ++state.since_vouched;
  if (uses_texture() && gray != nullptr && !gray->empty()) {
    detection.run([&] { update_texture(state, *gray, result, followed); });
    // The keyframe, from a run of frames the edges vouched for (as the texture's anchor): one
    // vouched frame alone may be a wrong pose (a first pose the edges moved off), and a
    // keyframe carries its pose's error into every relocalization from it.
    // And from a frame with the whole object inside the image (every model point
    // kKeyframeMarginPx inside it): a keyframe at the border holds only the part of the print
    // that was still in view.
    if (tracking_.relocalize && result.status == TargetStatus::ok && !result.uncertain &&
        state.texture.edge_vouched_run >= kTextureAnchorRun &&
        inside_image(result.cam_from_target, gray->size(), kKeyframeMarginPx))
      store_keyframe(state.keyframe, state.texture.frame, result.cam_from_target, state.faces_seen);
  }
  result.texture_followed = static_cast<int>(followed.size());
  if (texture.ok) result.texture_inliers = static_cast<int>(texture.inliers.size());
  result.detect_ms = detection.wall_ms;
  result.detect_cpu_ms = detection.cpu_ms;
  return result;
}

// Tracking from the last pose: the prediction places the points and edges searched.
ObjectTrack ObjectTracker::follow(const TargetState& state,
                                  const std::vector<cv::Point2d>& points_px, const cv::Mat* gray,
                                  DetectionClock& detection,
                                  const std::vector<TexturePoint>& followed,
                                  const TexturePose& texture) const {
  const Pose last = *state.last;
  const bool have_velocity = state.before.has_value();
  // Constant velocity between accepted frames (the camera of a recording moves smoothly).
  const Pose prediction = state.predict();
  ObjectTrack result;
  if (tracking_.use_points) {
    // Corners are found around the object only (a tenth of the frame's cost) when the frame is
    // given and no points were detected for it.
    if (points_px.empty() && gray != nullptr && !gray->empty() &&
        model_.detector == detect::TargetModel::PointDetector::corners) {
      const cv::Rect region = search_region({prediction, last}, gray->cols, gray->rows);
      std::vector<cv::Point2d> corners;
      detection.run([&] { corners = detect::detect_corners(*gray, region); });
      result = track_points(corners, prediction, state);
    } else {
      result = track_points(points_px, prediction, state);
    }
  }
  if (!edges_.empty() && gray != nullptr && !gray->empty()) {
    // Edges from the corners' pose and from the prediction: a wrong pose can fit the edges it
    // finds, but it predicts edges the image does not have, so the pose whose predicted edges
    // are best covered by image evidence wins. The last pose itself (no velocity) is the
    // fallback when both fail.
    std::vector<std::pair<Pose, bool>> starts;
    // The corners' pose, then the texture's (they measure this frame's motion where the
    // prediction only extrapolates the last), then the prediction: of equal coverage, the
    // earlier start's pose is kept.
    if (result.status == TargetStatus::ok) starts.emplace_back(result.cam_from_target, true);
    if (texture.ok) starts.emplace_back(texture.pose, false);
    starts.emplace_back(prediction, false);
    // Without a velocity (the first frame after an initial pose or a search found the object)
    // the object may have moved further than a tracked frame's range: the first pass searches
    // twice as far.
    const double range_px = tracking_.edge_range_px * (have_velocity ? 1.0 : kNoVelocityRange);
    std::vector<Pose> around = {prediction, last};
    if (result.status == TargetStatus::ok) around.push_back(result.cam_from_target);
    // One attempt at a range: the edges searched from each start, the best refined on its rival
    // lines, and the verdict.
    auto attempt = [&](double range, double grow_px) {
      std::optional<detect::EdgeImage> edge_image;
      cv::Rect region = search_region(around, gray->cols, gray->rows);
      if (grow_px > 0) {
        const int g = static_cast<int>(std::ceil(grow_px));
        region = cv::Rect(region.x - g, region.y - g, region.width + 2 * g, region.height + 2 * g) &
                 cv::Rect(0, 0, gray->cols, gray->rows);
      }
      detection.run([&] { edge_image.emplace(*gray, region); });
      ObjectTrack best;
      best.method = TrackMethod::edges_oi;
      std::vector<std::pair<Pose, bool>> tries = starts;
      bool fell_back = false;
      for (size_t k = 0; k < tries.size(); ++k) {
        ObjectTrack t =
            track_edges(*edge_image, state, tries[k].first, range, detection);
        if (t.status == TargetStatus::ok) {
          if (tries[k].second) t.method = TrackMethod::match_oi_edges;
          if (best.status != TargetStatus::ok || t.coverage > best.coverage + kCoverageMargin) best = std::move(t);
        }
        if (k + 1 == tries.size() && best.status != TargetStatus::ok && have_velocity && !fell_back) {
          tries.emplace_back(last, false);
          fell_back = true;
        }
      }
      if (best.status == TargetStatus::ok)
        detection.run([&] { disambiguate(*edge_image, *gray, state, best); });
      // The verdict: the pose is drawn only when the image vouches for it, by its outline's
      // evidence beyond chance (ObjectAcquirer::evidence; TrackingOptions::min_confidence). A pose
      // that fits the few edges it finds but predicts outline where the image has none (a track
      // slid off after a face turned edge-on, a part of the model on a look-alike) scores low;
      // outline beyond the image border is not counted against it.
      if (best.status == TargetStatus::ok) {
        detection.run([&] {
          const ObjectAcquirer::Evidence ev = pose_evidence(*gray, best.cam_from_target);
          best.confidence = ev.confidence;
          if (ev.samples < kMinSupportSamples || ev.confidence < tracking_.min_confidence)
            best.uncertain = true;
          // And every visible edge, creases too, mostly on image edges (acquisition's support): a
          // second reading of the same evidence that catches a pose whose outline lies on a
          // look-alike's (a plate's rim) while its creases lie on nothing: on the generated
          // benchmark's development seeds it halves the frames wrong and tracked at a small cost
          // in right ones (docs/TRACKING.md).
          if (!best.uncertain) {
            const GradientImage gradient(*gray, search_region({best.cam_from_target}, gray->cols, gray->rows));
            const Hypothesis h = acquirer_->support(gradient, best.cam_from_target);
            if (h.samples >= kMinSupportSamples && h.share() < kMinEdgeSupport) best.uncertain = true;
          }
        });
      }
      return best;
    };
    ObjectTrack best = attempt(range_px, 0);
    // A camera that accelerates (a pan starting, a swing) moves the object further than the
    // constant-velocity prediction's range: where the first attempt finds no pose at all, the
    // edges are searched kWideRange times as far, and that reading is taken only when the
    // verdict vouches for it. Not where the first attempt posed the object uncertain: it is
    // then in range but ambiguous, and a wider search only adds rivals (ViSP's die: 11 frames
    // drawn with the cube turned the wrong way). Development seeds (`object_bench --untimed`),
    // from a first pose, right and tracked / wrong and tracked: seeds 1-40 214 / 33 -> 243 / 28,
    // seeds 3000-3099 373 / 67 -> 476 / 71 (widening after uncertain poses too: 262 / 38 and
    // 604 / 104).
    if (best.status != TargetStatus::ok) {
      ObjectTrack wide = attempt(kWideRange * range_px, (kWideRange - 1) * range_px);
      if (wide.status == TargetStatus::ok && !wide.uncertain) best = std::move(wide);
    }
    if (texture.ok) detection.run([&] { weigh_texture(*gray, followed, texture, best); });
    if (best.status == TargetStatus::ok || !tracking_.use_points) result = std::move(best);
  }
  if (result.status == TargetStatus::ok && !within_motion_gate(last, result.cam_from_target)) {
    result.status = TargetStatus::not_converged;  // an accepted pose cannot jump
  }
  return result;
}

// Edges with a rival (issue: no silent wrong poses). An image edge parallel to an observed one,
// a few pixels beside it and about as well supported (a plate under the object, a block beside
// it, a printed border), can take the model edge's place: the moving-edge search keeps the
// strongest step, which need not be the object's. Beside each observed outline edge (from
// kRivalGapPx to kRivalGapPx + edge_range_px away, either side) the image is scanned for a
// parallel step most samples agree on, and a line is fitted there; an edge with such a rival
// is ambiguous, and the choice between its lines is made by the whole model below. Where
// no choice fits, or two fit about as well, the pose is marked uncertain: it may be right, but
// the image does not vouch for it.
bool ObjectTracker::same_up_to_symmetry(const Pose& a, const Pose& b) const {
  // The same explanation of the image: the model's points projected within kSamePlacePx of
  // each other on average, for some symmetry of the model.
  for (const Pose& sym : acquirer_->symmetries()) {
    const Pose variant = b * sym;
    double sum = 0;
    int n = 0;
    for (const Vec3& p : model_.points) {
      const Vec3 qa = a * p, qb = variant * p;
      if (!(qa.z() > kNearZ && qb.z() > kNearZ)) continue;
      sum += (camera_.project(qa) - camera_.project(qb)).norm();
      ++n;
    }
    if (n > 0 && sum / n <= kSamePlacePx) return true;
  }
  return false;
}

bool ObjectTracker::uses_texture() const {
  return tracking_.texture && !model_.faces.empty() && !edges_.empty();
}

// The texture's part of the verdict: an edge pose the outline leaves uncertain is vouched for
// when the texture pose's inliers agree with it. The converse (an edge pose the outline vouched
// for made uncertain where the texture disagrees) was tried and dropped: the texture pose
// carries the error of the pose it was anchored at, and where the edges corrected that error
// both readings explained the outline alike (the rendered edge_on sequence: 4 right frames made
// uncertain against 1; development seeds 1-40: 8 fewer wrong frames tracked, 29 fewer right).
void ObjectTracker::weigh_texture(const cv::Mat& gray, const std::vector<TexturePoint>& followed,
                                  const TexturePose& texture, ObjectTrack& best) const {
  // The share of the texture pose's inliers within kTextureAgreePx of a pose.
  auto agreeing = [&](const Pose& pose) {
    int near = 0;
    for (int i : texture.inliers)
      near += texture_residual_px(followed[static_cast<size_t>(i)], pose, camera_) <= kTextureAgreePx;
    return near / static_cast<double>(texture.inliers.size());
  };
  if (best.status == TargetStatus::ok) {
    const double share = agreeing(best.cam_from_target);
    if (best.uncertain && share >= kTextureAgreeShare && tracking_.texture_vouches) {
      best.uncertain = false;
      best.vouched_by_texture = true;
    }
    return;
  }
  // Where the edges gave no pose, the texture's own is kept, uncertain: the track goes on (the
  // next frame predicts from it) but is not drawn. Drawn, it was wrong more often than right on
  // the generated benchmark's development seeds 1-40 (12 frames over 5 px, none within 2 px):
  // the points carry the error of the pose they were seeded at, and a frame the edges lose is
  // one where nothing corrects it.
  ObjectTrack t;
  t.status = TargetStatus::ok;
  t.method = TrackMethod::texture_oi;
  t.cam_from_target = texture.pose;
  t.rms_px = texture.rms_px;
  t.points = static_cast<int>(texture.inliers.size());
  t.confidence = pose_evidence(gray, texture.pose).confidence;
  t.uncertain = true;
  best = std::move(t);
}

// After the verdict. A pose the image vouched for keeps the points that fit it, places them again
// and seeds new ones; a new track (found by the whole-frame search) starts afresh. Anything else
// ends the texture: the points are used one frame past a vouched pose and no further (LK's drift
// along curved print grows with each frame followed unchecked:
// TexturePoints.FollowedPointsGiveTheNextFramesPose).
void ObjectTracker::update_texture(TargetState& state, const cv::Mat& gray,
                                   const ObjectTrack& result,
                                   const std::vector<TexturePoint>& followed) const {
  TextureTrack& track = state.texture;
  if (result.status == TargetStatus::ok && !result.uncertain) {
    // A run of frames the edges vouched for, unbroken: a pose the texture vouched for continues
    // it without adding to it, a new track (the search) starts it again.
    if (result.found_by_search) track.edge_vouched_run = 0;
    if (!result.vouched_by_texture) ++track.edge_vouched_run;
    // Kept points are placed again at this pose: LK drifts along curved print (a pip's rim, a
    // logo's stroke) by a tenth to half a pixel a frame, the same way forwards and back, so
    // that a point's place would otherwise wander from where it was seeded. Placed again, it
    // carries this pose's error instead, which the edges vouched for.
    const TextureFaces faces{&model_.points, &model_.faces, &face_normals_};
    std::vector<TexturePoint> keep;
    if (!result.found_by_search) {
      for (TexturePoint p : followed)
        if (texture_residual_px(p, result.cam_from_target, camera_) <= kTextureAgreePx &&
            place_on_face(p, result.cam_from_target, state.faces_seen, faces, camera_))
          keep.push_back(p);
    }
    track.points = std::move(keep);
    seed_texture(track, gray, result.cam_from_target, state.faces_seen, faces, camera_);
    return;
  }
  track.clear();
}

bool ObjectTracker::inside_image(const Pose& pose, cv::Size size, double margin_px) const {
  for (const Vec3& p : model_.points) {
    const Vec3 q = pose * p;
    if (!(q.z() > kNearZ)) return false;
    const Vec2 u = camera_.project(q);
    if (!(u.x() >= margin_px && u.y() >= margin_px && u.x() <= size.width - 1 - margin_px &&
          u.y() <= size.height - 1 - margin_px))
      return false;
  }
  return true;
}

ObjectAcquirer::Evidence ObjectTracker::pose_evidence(const cv::Mat& gray, const Pose& pose) const {
  if (!acquirer_ || gray.empty()) return {};
  const GradientImage gradient(gray, acquirer_->evidence_region(pose, gray.size()));
  return acquirer_->evidence(gradient, pose);
}

void ObjectTracker::disambiguate(const detect::EdgeImage& image, const cv::Mat& gray,
                                 const TargetState& state, ObjectTrack& r) const {
  if (r.edges.empty()) return;
  // Creases are searched only close to where the pose puts them (kCreaseRangePx): a printed
  // seam beside one is not taken for it, and is no rival.
  const std::vector<bool> seen = faces_seen(r.cam_from_target, state.faces_seen);
  const detect::EdgeSearchOptions options;
  // Each edge's candidate lines: its own, and a rival on either side.
  std::vector<std::vector<detect::EdgeObservation>> rivals(r.edges.size());
  int ambiguous = 0;
  for (size_t k = 0; k < r.edges.size(); ++k) {
    const detect::EdgeObservation& o = r.edges[k];
    const cv::Point2d d = o.b - o.a;
    const double len = std::hypot(d.x, d.y);
    if (!(len > 0) || is_crease(r.edge_ids[k], seen)) continue;
    const cv::Point2d n(-d.y / len, d.x / len);
    // A cheap scan first (most edges have no rival); a line is fitted where one shows.
    for (double offset : image.parallel_steps(o, kRivalGapPx, tracking_.edge_range_px, kRivalShare,
                                              options)) {
      const cv::Point2d shift = offset * n;
      detect::EdgeSearchOptions near = options;
      near.range_px = kRivalFitRangePx;
      detect::EdgeObservation other = image.search(o.a + shift, o.b + shift, near);
      if (!other.found || other.inliers < kRivalShare * o.inliers) continue;
      const double apart = (point_line_distance(other.a, o.a, o.b) + point_line_distance(other.b, o.a, o.b)) / 2;
      if (apart < kRivalGapPx) continue;
      rivals[k].push_back(std::move(other));
    }
    ambiguous += !rivals[k].empty();
  }
  r.ambiguous_edges = ambiguous;
  if (ambiguous == 0) return;
  // Every choice of line for the ambiguous edges (their own, or a rival), the pose refitted to
  // each: the rigid model fits the right choice and leaves the others a residual (the object's
  // far edges cannot be where its near edges say and on the rival too). The best is taken when
  // it fits within max_rms_px and no other choice fits nearly as well (kRivalResidualRatio);
  // otherwise the pose is uncertain.
  std::vector<size_t> ambiguous_at;
  size_t combinations = 1;
  for (size_t k = 0; k < r.edges.size(); ++k)
    if (!rivals[k].empty()) {
      ambiguous_at.push_back(k);
      combinations *= rivals[k].size() + 1;
    }
  if (combinations > kMaxRivalChoices) {
    r.uncertain = true;
    return;
  }
  // A choice may also leave an ambiguous edge out: its own line may be the rival's, and the
  // object's edge weaker than the search's threshold (a dark face against a dark plate). Leaving
  // out always lowers the residual, so a choice that keeps every edge is preferred whenever one
  // fits within kConsistentFitPx; otherwise the fewest edges are left out (at most
  // kMaxLeftOut, and kMinEdges must stay).
  struct Choice {
    std::vector<int> pick;  // per ambiguous edge: 0 its own line, i > 0 rival i - 1, -1 left out
    int left_out = 0;
    PoseResult fit;
    double worst_px = 0;  // the edge furthest from its line at the fitted pose
    std::vector<detect::EdgeObservation> obs;
    std::vector<int> ids;
  };
  std::vector<Choice> choices;
  size_t with_leaving_out = 1;
  for (size_t a : ambiguous_at) with_leaving_out *= rivals[a].size() + 2;
  if (with_leaving_out > kMaxRivalChoices) with_leaving_out = combinations;  // keep every edge
  const bool may_leave_out = with_leaving_out != combinations;
  for (size_t c = 0; c < with_leaving_out; ++c) {
    Choice choice;
    choice.pick.resize(ambiguous_at.size());
    size_t rest = c;
    for (size_t a = 0; a < ambiguous_at.size(); ++a) {
      const size_t here = rivals[ambiguous_at[a]].size() + (may_leave_out ? 2 : 1);
      const int v = static_cast<int>(rest % here);
      rest /= here;
      choice.pick[a] = v == static_cast<int>(here) - 1 && may_leave_out ? -1 : v;
      choice.left_out += choice.pick[a] < 0;
    }
    if (choice.left_out > kMaxLeftOut) continue;
    for (size_t k = 0; k < r.edges.size(); ++k) {
      const auto at = std::find(ambiguous_at.begin(), ambiguous_at.end(), k);
      const int p = at == ambiguous_at.end() ? 0 : choice.pick[static_cast<size_t>(at - ambiguous_at.begin())];
      if (p < 0) continue;
      choice.obs.push_back(p == 0 ? r.edges[k] : rivals[k][static_cast<size_t>(p - 1)]);
      choice.ids.push_back(r.edge_ids[k]);
    }
    if (static_cast<int>(choice.obs.size()) < kMinEdges) continue;
    std::vector<ImageLine> lines;
    for (const auto& o : choice.obs)
      lines.push_back({camera_.normalized_from_pixel(Vec2(o.a.x, o.a.y)),
                       camera_.normalized_from_pixel(Vec2(o.b.x, o.b.y))});
    choice.fit = refine_on_edges(r.cam_from_target, choice.obs, choice.ids, lines);
    if (!choice.fit.ok() || !std::isfinite(choice.fit.residual_rms)) continue;
    for (size_t k = 0; k < choice.obs.size(); ++k)
      choice.worst_px = std::max(
          choice.worst_px, edge_residual_px(choice.fit.cam_from_object, choice.obs[k], choice.ids[k]));
    choices.push_back(std::move(choice));
  }
  // Fewest edges left out among those that fit; by residual within that.
  std::sort(choices.begin(), choices.end(), [&](const Choice& a, const Choice& b) {
    const bool fa = a.fit.residual_rms <= kConsistentFitPx, fb = b.fit.residual_rms <= kConsistentFitPx;
    if (fa != fb) return fa;
    if (fa && a.left_out != b.left_out) return a.left_out < b.left_out;
    return a.fit.residual_rms < b.fit.residual_rms;
  });
  if (choices.empty() || !(choices[0].fit.residual_rms <= tracking_.max_rms_px)) {
    r.uncertain = true;
    return;
  }
  // Two choices about as good (as many edges kept, their worst edges about as close to their
  // lines: a wrong line shows in its own edge's residual, diluted in the RMS of all) leave the
  // pose undecided, unless the edges' look in the last vouched-for frame tells them apart: the
  // same polarity and about the same contrast (ViSP's moving edges keep each site's contrast
  // the same way). Without that memory, or where it does not separate them by
  // kMemoryMargin, the pose is uncertain.
  std::vector<const Choice*> contenders = {&choices[0]};
  for (size_t i = 1; i < choices.size(); ++i)
    if (choices[i].left_out == choices[0].left_out &&
        choices[i].worst_px < kRivalResidualRatio * std::max(choices[0].worst_px, kRivalFloorPx))
      contenders.push_back(&choices[i]);
  const Choice* chosen = contenders[0];
  // Of the choices the rigid model fits (kConsistentFitPx, as many edges kept), the one whose
  // pose explains the most of the image wins by kExplainedMargin (its whole outline against
  // chance, ObjectAcquirer::evidence): a row of pips or a plate's rim beside an edge fits the
  // lines about as well, but not the rest of the outline. Choices that put the model in the same
  // place are one. Where the evidence does not decide, the contenders by residual go on to the
  // edges' memory below.
  std::vector<const Choice*> fitting = contenders;
  for (const Choice& c : choices)
    if (c.left_out == choices[0].left_out && c.fit.residual_rms <= kConsistentFitPx &&
        std::find(fitting.begin(), fitting.end(), &c) == fitting.end())
      fitting.push_back(&c);
  bool decided = fitting.size() == 1;
  if (!decided) {
    std::vector<double> explained;
    for (const Choice* c : fitting)
      explained.push_back(pose_evidence(gray, c->fit.cam_from_object).confidence);
    size_t top = 0;
    for (size_t i = 1; i < explained.size(); ++i)
      if (explained[i] > explained[top]) top = i;
    decided = true;
    for (size_t i = 0; i < explained.size() && decided; ++i)
      if (i != top && explained[top] < explained[i] + kConfidenceMargin &&
          !same_up_to_symmetry(fitting[i]->fit.cam_from_object, fitting[top]->fit.cam_from_object))
        decided = false;
    if (decided) chosen = fitting[top];
  }
  if (!decided && contenders.size() == 1) decided = true;  // the residual decides
  if (!decided) {
    std::vector<bool> ambiguous_id(edges_.size(), false);  // by model edge
    for (size_t a : ambiguous_at) ambiguous_id[static_cast<size_t>(r.edge_ids[a])] = true;
    auto memory_cost = [&](const Choice& c, bool* known) {
      double cost = 0;
      *known = true;
      for (size_t k = 0; k < c.obs.size(); ++k) {
        const size_t id = static_cast<size_t>(c.ids[k]);
        if (!ambiguous_id[id]) continue;
        if (id >= state.edge_strength.size() || !(state.edge_strength[id] > 0) ||
            !(c.obs[k].strength > 0)) {
          *known = false;
          return 0.0;
        }
        cost += (c.obs[k].polarity != state.edge_polarity[id]) +
                std::abs(std::log(c.obs[k].strength / state.edge_strength[id]));
      }
      return cost;
    };
    std::vector<double> costs;
    bool all_known = true;
    for (const Choice* c : contenders) {
      bool known = false;
      costs.push_back(memory_cost(*c, &known));
      all_known = all_known && known;
    }
    size_t lowest = 0;
    for (size_t i = 1; i < costs.size(); ++i)
      if (costs[i] < costs[lowest]) lowest = i;
    bool separated = all_known;
    for (size_t i = 0; i < costs.size() && separated; ++i)
      if (i != lowest && costs[i] < costs[lowest] + kMemoryMargin) separated = false;
    if (separated)
      chosen = contenders[lowest];
    else
      r.uncertain = true;
  }
  const Choice& best = *chosen;
  if (!(best.fit.residual_rms <= kConsistentFitPx)) r.uncertain = true;
  for (int p : best.pick) r.corrected_edges += p != 0;
  r.edges = best.obs;
  r.edge_ids = best.ids;
  r.cam_from_target = best.fit.cam_from_object;
  r.rms_px = best.fit.residual_rms;
}

void ObjectTracker::prepare(cv::Size frame) const {
  if (!tracking_.acquire || !acquirer_ || !acquirer_->possible() || frame.area() <= 0) return;
  const cv::Mat blank = cv::Mat::zeros(frame, CV_8U);
  detect::detect_corners(blank, kSearchCorners);
  long cursor = 0;
  acquirer_->search(GradientImage(blank), {}, &cursor, nullptr);
}

// The whole-frame search (object_acquisition.hpp): hypotheses from the frame's corner
// junctions, the best few followed on the image as a tracked frame would be (points and edges
// from the hypothesis as the prediction), and confirmed only when the refined pose's visible
// edges are kConfirmSupport on image edges. Of the confirmed, the most supported wins; after a
// loss, among those about as well supported (kNearBestSupport), the one closest to the last
// pose: a symmetric object (a cube) offers its symmetric poses equally, and the motion so far
// says which one it is.
ObjectTrack ObjectTracker::acquire(const TargetState& state, long* cursor,
                                   const std::vector<cv::Point2d>& points_px, const cv::Mat* gray,
                                   DetectionClock& detection, double spent_ms) const {
  if (gray == nullptr || gray->empty() || !acquirer_->possible()) {
    // A bare point set (blobs): the correspondence search over the frame's points alone.
    if (model_.detector != detect::TargetModel::PointDetector::corners && !points_px.empty())
      return acquire_points(points_px, gray != nullptr ? gray->size() : cv::Size(), state);
    return {};
  }
  ObjectTrack out;
  out.searched = true;
  // The budget (TrackingOptions::search_budget_ms at 640 x 480, scaled by the frame's pixels):
  // the whole frame's image steps and the basis search get kSearchShare of it, the
  // confirmations the rest; a confirmation is not started when the last one's time would run
  // past the end.
  using Clock = std::chrono::steady_clock;
  // What a relocalization already spent this frame comes out of it (a search that has nothing
  // left stops at its first clock check, exhausted, and the next frame goes on).
  const double full_ms = tracking_.search_budget_ms * static_cast<double>(gray->size().area()) / kBudgetPixels;
  const double budget_ms = full_ms > 0 ? std::max(kMinLeftMs, full_ms - spent_ms) : 0.0;
  const Clock::time_point begin = Clock::now();
  const Clock::time_point end =
      begin + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(budget_ms));
  const Clock::time_point search_end =
      begin + std::chrono::duration_cast<Clock::duration>(
                  std::chrono::duration<double, std::milli>(kSearchShare * budget_ms));
  const bool timed = budget_ms > 0;
  std::vector<cv::Point2d> corners;
  std::optional<GradientImage> gradient;
  std::vector<Hypothesis> hypotheses;
  detection.run([&] {
    corners = detect::detect_corners(*gray, kSearchCorners);
    gradient.emplace(*gray);
    hypotheses = acquirer_->search(*gradient, corners, cursor, &out.search, timed ? &search_end : nullptr);
  });
  std::vector<size_t> order(hypotheses.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  const Pose* prior = state.last ? &*state.last : nullptr;
  auto near_best = [&](const Hypothesis& h, int best) {
    return h.supported >= kNearBestSupport * best;
  };
  if (prior && !hypotheses.empty()) {
    const int best = hypotheses.front().supported;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      const bool na = near_best(hypotheses[a], best), nb = near_best(hypotheses[b], best);
      if (na != nb) return na;
      if (!na) return false;
      return rotation_error_rad(prior->rotation, hypotheses[a].pose.rotation) <
             rotation_error_rad(prior->rotation, hypotheses[b].pose.rotation);
    });
  }
  struct Confirmed {
    ObjectTrack track;
    ObjectAcquirer::Evidence evidence;
  };
  std::vector<Confirmed> confirmed;
  // The longest confirmation so far (this frame's or an earlier one's, and at first
  // kFirstConfirmationShare of the budget): none is started that would likely end past it.
  Clock::duration& longest = longest_confirmation_;
  const Clock::duration first_guess = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double, std::milli>(kFirstConfirmationShare * budget_ms));
  for (size_t k = 0; k < order.size() && k < static_cast<size_t>(kRefinedHypotheses); ++k) {
    const Clock::time_point t0 = Clock::now();
    if (timed && t0 + std::max(longest, first_guess) > end) {
      out.search.exhausted = true;
      break;
    }
    auto confirm = [&]() -> std::optional<Confirmed> {
      TargetState trial;
      trial.started = true;
      trial.last = hypotheses[order[k]].pose;
      ObjectTrack t = follow(trial, points_px, gray, detection, {}, TexturePose{});
      if (t.status != TargetStatus::ok) return std::nullopt;
      const Hypothesis check = acquirer_->support(*gradient, t.cam_from_target);
      // Confirmed: the refined pose's edges on image edges, and most of them in view (a pose
      // that puts most of the object outside the image rests on too little to be taken).
      // And its corners end its silhouette: the image shows no larger object around it.
      if (check.share() < kConfirmSupport || check.in_view() < kConfirmInView ||
          acquirer_->overrun(*gradient, t.cam_from_target) > kMaxOverrun)
        return std::nullopt;
      const ObjectAcquirer::Evidence evidence = acquirer_->evidence(*gradient, t.cam_from_target);
      return Confirmed{std::move(t), evidence};
    };
    std::optional<Confirmed> c = confirm();
    longest = std::max(longest, Clock::now() - t0);
    if (c) confirmed.push_back(std::move(*c));
  }
  if (confirmed.empty()) return out;
  // Whole models weighed (issue: acquisition): the hypothesis that explains the most outline
  // beyond chance wins (a tower of the model on a cube explains the cube's outline, but the
  // rest of the model's outline finds nothing); of those within kNearBestExplained of it, the
  // one closest to the last pose after a loss. Another confirmed pose, not the same one up to
  // the model's symmetries, that explains nearly as much (kExplainedMargin) leaves the reading
  // undecided: uncertain.
  double best = 0;
  for (const Confirmed& c : confirmed) best = std::max(best, c.evidence.explained);
  const Confirmed* chosen = nullptr;
  for (const Confirmed& c : confirmed) {
    if (c.evidence.explained < kNearBestExplained * best) continue;
    if (!chosen) {
      chosen = &c;
    } else if (prior) {
      if (rotation_error_rad(prior->rotation, c.track.cam_from_target.rotation) <
          rotation_error_rad(prior->rotation, chosen->track.cam_from_target.rotation))
        chosen = &c;
    } else if (c.evidence.explained > chosen->evidence.explained) {
      chosen = &c;
    }
  }
  bool rival = false;
  for (const Confirmed& c : confirmed) {
    if (&c == chosen || c.evidence.explained * (1 + kExplainedMargin) < chosen->evidence.explained)
      continue;
    if (!same_up_to_symmetry(c.track.cam_from_target, chosen->track.cam_from_target)) rival = true;
  }
  const AcquisitionStats stats = out.search;
  out = chosen->track;
  if (rival) {
    out.uncertain = out.assignment_open = true;
  }
  // Of the poses the image cannot tell apart (the model's symmetries), the one closest to the
  // last pose, after a loss; the search's own otherwise.
  if (prior) {
    Pose best_variant = out.cam_from_target;
    for (const Pose& s : acquirer_->symmetries()) {
      const Pose variant = out.cam_from_target * s;
      if (rotation_error_rad(prior->rotation, variant.rotation) <
          rotation_error_rad(prior->rotation, best_variant.rotation))
        best_variant = variant;
    }
    out.cam_from_target = best_variant;
  }
  out.searched = out.found_by_search = true;
  out.search = stats;
  return out;
}

// Blobs without faces: DeMenthon & Davis 1995 sec. 12's search over the frame's points alone, when
// they are few enough for it (kMaxSearchPoints); the pose must fit every model point within
// max_rms_px.
ObjectTrack ObjectTracker::acquire_points(const std::vector<cv::Point2d>& points_px,
                                          cv::Size frame, const TargetState& state) const {
  ObjectTrack out;
  out.method = TrackMethod::match_oi;
  if (points_px.size() < model_.points.size()) return out;
  out.searched = true;
  std::vector<Vec2> image;
  for (size_t k = 0; k < points_px.size() && k < kMaxSearchPoints; ++k)
    image.push_back(camera_.normalized_from_pixel(Vec2(points_px[k].x, points_px[k].y)));
  MatchOptions options = point_match_options();
  options.max_bases = tracking_.search_max_bases;
  options.budget_ms = tracking_.search_budget_ms *
                      (frame.area() > 0 ? static_cast<double>(frame.area()) / kBudgetPixels : 1.0);
  const MatchResult m = match_points(model_.points, image, options);
  out.search.exhausted = m.exhausted;
  if (!m.pose.ok()) return out;
  // Without a prior nothing chooses between readings that fit alike (a symmetric target, the
  // planar pose's two minima, chance readings in clutter): posed, but not vouched for. After a
  // short loss of a track that was vouched for, its last pose chooses (DeMenthon & Davis 1995
  // sec. 17: the deformation "and the difference from the previous pose") when exactly one of
  // the readings lies within the motion gate of it.
  out.uncertain = out.assignment_open = m.ambiguous;
  std::vector<int> assignment = m.assignment;
  Pose pose = m.pose.cam_from_object;
  if (m.ambiguous && state.vouched_pose && state.since_vouched <= kVouchedMisses) {
    const Pose& last = *state.vouched_pose;
    // The readings near the last pose (the chosen one first: rivals come best first); one
    // assignment among them decides which spot is which, and one reading decides the pose.
    std::vector<std::pair<std::vector<int>, Pose>> near;
    if (within_motion_gate(last, pose)) near.emplace_back(assignment, pose);
    for (const MatchRival& rival : m.rivals)
      if (within_motion_gate(last, rival.cam_from_object))
        near.emplace_back(rival.assignment, rival.cam_from_object);
    const bool one_assignment =
        !near.empty() && std::all_of(near.begin(), near.end(), [&](const auto& r) {
          return r.first == near.front().first;
        });
    if (one_assignment) {
      assignment = near.front().first;
      pose = near.front().second;
      out.assignment_open = false;
      out.uncertain = near.size() > 1;
    }
  }
  std::vector<Vec2> matched;
  for (int j : assignment) matched.emplace_back(points_px[j].x, points_px[j].y);
  out.rms_px = reprojection_rms_px(camera_, pose, model_.points, matched);
  out.points = static_cast<int>(matched.size());
  if (!(out.rms_px <= tracking_.max_rms_px)) return out;
  out.status = TargetStatus::ok;
  out.cam_from_target = pose;
  out.found_by_search = true;
  return out;
}

// The part of the frame the edge search can reach from these poses: the projected model's
// bounding box, widened by the search range, the second pass's drift and the smoothing kernel.
cv::Rect ObjectTracker::search_region(const std::vector<Pose>& poses, int width,
                                      int height) const {
  double x0 = width, y0 = height, x1 = 0, y1 = 0;
  for (const Pose& pose : poses)
    for (const Vec3& p : model_.points) {
      const Vec3 q = pose * p;
      if (!(q.z() > 0)) return {0, 0, width, height};
      const Vec2 px = camera_.project(q);
      x0 = std::min(x0, px.x());
      y0 = std::min(y0, px.y());
      x1 = std::max(x1, px.x());
      y1 = std::max(y1, px.y());
    }
  const double margin = std::max((kNoVelocityRange + 1) * tracking_.edge_range_px, tracking_.gate_px) +
                        kRegionMarginPx;  // edges (the widest first pass, its drift), corners
  const cv::Rect r(static_cast<int>(std::floor(std::max(0.0, x0 - margin))),
                   static_cast<int>(std::floor(std::max(0.0, y0 - margin))), 0, 0);
  const int right = static_cast<int>(std::ceil(std::min<double>(width, x1 + margin)));
  const int bottom = static_cast<int>(std::ceil(std::min<double>(height, y1 + margin)));
  return {r.x, r.y, std::max(0, right - r.x), std::max(0, bottom - r.y)};
}

// The last good pose predicts where each visible point projects; detected points within the
// gate are the candidates, and the assignment is found by the minimum POS deformation with that
// prior (DeMenthon & Davis 1995 sec. 12, 17), then refined by OI. A fit worse than max_rms_px
// counts as lost.
MatchOptions ObjectTracker::point_match_options() const {
  MatchOptions options;
  options.noise = camera_.normalized_length(tracking_.point_noise_px);
  if (tracking_.facing) options.facing = &*tracking_.facing;
  return options;
}

ObjectTrack ObjectTracker::track_points(const std::vector<cv::Point2d>& points_px,
                                        const Pose& prediction, const TargetState& state) const {
  // The prediction decides between readings only when it came from a pose the image vouched
  // for; which spot is which is known when the last pose's assignment was decided.
  const bool vouched = state.vouched, assignment_known = state.assignment_known;
  ObjectTrack r;
  r.method = TrackMethod::match_oi;
  // Visible points: those of a face turned towards the camera.
  std::vector<bool> visible(model_.points.size(), model_.faces.empty());
  for (size_t f = 0; f < model_.faces.size(); ++f) {
    const Vec3 a = prediction * model_.points[model_.faces[f][0]];
    if ((prediction.rotation * face_normals_[f]).dot(a) < 0)
      for (int k : model_.faces[f]) visible[k] = true;
  }
  // Of the visible corners, keep those on the outline (the convex hull of their predicted
  // projections): against the background they are sharp corners, while a corner inside the
  // outline sits among the object's own texture corners (on ViSP's cube, keeping them lets the
  // track drift onto the texture).
  std::vector<int> visible_ids;
  std::vector<cv::Point2f> projected;
  for (size_t i = 0; i < model_.points.size(); ++i)
    if (visible[i]) {
      const Vec3 q = prediction * model_.points[i];
      if (!(q.z() > 0)) continue;
      const Vec2 px = camera_.project(q);
      visible_ids.push_back(static_cast<int>(i));
      projected.emplace_back(static_cast<float>(px.x()), static_cast<float>(px.y()));
    }
  std::vector<Vec3> object;
  if (model_.detector != detect::TargetModel::PointDetector::corners) {
    for (int i : visible_ids) object.push_back(model_.points[i]);  // spots: every one is clean
  } else if (projected.size() >= 3) {
    std::vector<int> hull;
    cv::convexHull(projected, hull);
    for (int h : hull) object.push_back(model_.points[visible_ids[h]]);
  }
  std::vector<cv::Point2d> candidates_px;
  for (const auto& c : points_px)
    for (const Vec3& o : object) {
      const Vec3 q = prediction * o;
      if (q.z() > 0 && (camera_.project(q) - Vec2(c.x, c.y)).norm() < tracking_.gate_px) {
        candidates_px.push_back(c);
        break;
      }
    }
  r.points = static_cast<int>(object.size());
  std::vector<Vec2> candidates;
  for (const auto& p : candidates_px) candidates.push_back(camera_.normalized_from_pixel(Vec2(p.x, p.y)));
  const bool spots = model_.detector != detect::TargetModel::PointDetector::corners;
  auto attempt = [&](const std::vector<Vec3>& points) {
    ObjectTrack t = r;
    t.points = static_cast<int>(points.size());
    if (points.size() < 4 || candidates_px.size() < points.size()) return t;
    MatchOptions options = point_match_options();
    options.prior = &prediction;
    options.gate = tracking_.gate_px / camera_.fx;
    options.confirm = 8;
    const MatchResult m = match_points(points, candidates, options);
    if (!m.pose.ok()) return t;
    // Readings the image cannot tell apart: the prediction decides only when it came from a
    // pose that was vouched for and the rivals lie outside the motion gate around it (DeMenthon
    // & Davis 1995 sec. 17: the deformation "and the difference from the previous pose"). A
    // rival with the same assignment (the planar pose's other minimum) leaves the pose open but
    // not which spot is which; one with another assignment leaves that open too.
    for (const MatchRival& rival : m.rivals)
      if (!vouched || within_motion_gate(prediction, rival.cam_from_object)) {
        t.uncertain = true;
        t.assignment_open |= rival.assignment != m.assignment;
      }
    if (!assignment_known) t.assignment_open = t.uncertain = true;
    std::vector<Vec2> matched_px;
    for (int j : m.assignment) matched_px.emplace_back(candidates_px[j].x, candidates_px[j].y);
    t.rms_px = reprojection_rms_px(camera_, m.pose.cam_from_object, points, matched_px);
    if (!(t.rms_px <= tracking_.max_rms_px)) return t;
    t.status = TargetStatus::ok;
    t.cam_from_target = m.pose.cam_from_object;
    // Spots fit to a few hundredths of a pixel when the reading is right; a residual several
    // times the centroids' noise is a stray spot or a wrong reading (posed, not drawn).
    if (spots && t.rms_px > kSpotResidualNoises * tracking_.point_noise_px) t.uncertain = true;
    return t;
  };
  r = attempt(object);
  // A spot hidden (behind another, or merged with a stray one) leaves its model point nothing or
  // a stand-in: spots are matched again without each point in turn when the whole set fails or
  // fits worse than the centroids' noise explains, and the best fit without one is taken when
  // it halves the residual (with five left at least: four spots fit a plate with two degrees of
  // freedom to spare, too few to tell a stray spot).
  if (spots && object.size() >= 6 &&
      (r.status != TargetStatus::ok || r.rms_px > 2 * tracking_.point_noise_px)) {
    std::optional<ObjectTrack> best;
    for (size_t skip = 0; skip < object.size(); ++skip) {
      std::vector<Vec3> fewer;
      for (size_t i = 0; i < object.size(); ++i)
        if (i != skip) fewer.push_back(object[i]);
      ObjectTrack t = attempt(fewer);
      if (t.status == TargetStatus::ok && (!best || t.rms_px < best->rms_px)) best = std::move(t);
    }
    if (best && (r.status != TargetStatus::ok || best->rms_px < 0.5 * r.rms_px)) r = *best;
  }
  return r;
}

// An edge between two faces seen (rather than on the outline), for the faces seen at a pose.
bool ObjectTracker::is_crease(int edge, const std::vector<bool>& seen) const {
  return std::count_if(edges_[edge].faces.begin(), edges_[edge].faces.end(),
                       [&](int f) { return seen[f]; }) > 1;
}

// Faces seen at a pose, with the hysteresis above relative to the last accepted frame.
std::vector<bool> ObjectTracker::faces_seen(const Pose& pose,
                                             const std::vector<bool>& before) const {
  return faces_seen(face_cosines(geometry_, pose, kNearZ), before);
}

std::vector<bool> ObjectTracker::faces_seen(const std::vector<double>& cosines,
                                             const std::vector<bool>& before) const {
  std::vector<bool> seen(cosines.size(), false);
  for (size_t f = 0; f < cosines.size(); ++f)
    seen[f] = cosines[f] > (before.empty() || before[f] ? disappear_cos_ : appear_cos_);
  return seen;
}

std::vector<detect::EdgeObservation> ObjectTracker::observe(const detect::EdgeImage& image,
                                                            const Pose& pose, double range_px,
                                                            std::vector<int>* edge_ids,
                                                            int* samples, bool creases,
                                                            const std::vector<bool>& before) const {
  const std::vector<double> cosines = face_cosines(geometry_, pose, kNearZ);
  const std::vector<bool> seen = faces_seen(cosines, before);
  const std::vector<bool> narrow =
      narrow_slivers(geometry_, pose, camera_, cosines, seen, kNarrowSliverPx);
  detect::EdgeSearchOptions options;
  options.range_px = range_px;
  std::vector<detect::EdgeObservation> out;
  edge_ids->clear();
  *samples = 0;
  for (size_t e = 0; e < edges_.size(); ++e) {
    const Edge& edge = edges_[e];
    const EdgeRole role = edge_role(edge.faces, cosines, seen, narrow);
    if (role == EdgeRole::hidden || (role == EdgeRole::crease && !creases)) continue;
    options.range_px = role == EdgeRole::outline ? range_px : std::min(range_px, kCreaseRangePx);
    Vec3 ma, mb;
    if (!in_front(pose, static_cast<int>(e), &ma, &mb)) continue;
    Vec2 pa = camera_.project(pose * ma), pb = camera_.project(pose * mb);
    // The part inside the image is searched (its ends, not the projected edge's, leave out the
    // end margin: an edge running off the image, or from behind the camera, has thousands of
    // pixels outside it).
    if (!clip_to_image(image.size(), &pa, &pb)) continue;
    if ((pa - pb).norm() < kMinEdgeLengthPx) continue;
    detect::EdgeObservation o = image.search(to_cv(pa), to_cv(pb), options);
    *samples += o.samples;
    if (!o.found) continue;
    out.push_back(std::move(o));
    edge_ids->push_back(static_cast<int>(e));
  }
  return out;
}

// The part of a model edge in front of the camera's near plane (kNearZ) at a pose, in object
// coordinates (issue: unlabeled objects, item 2: the view frustum). An edge that crosses the
// plane is cut there, so that its visible part is projected, searched and fitted; one wholly
// behind it is not seen.
bool ObjectTracker::in_front(const Pose& pose, int edge, Vec3* a, Vec3* b) const {
  const Edge& e = edges_[static_cast<size_t>(edge)];
  *a = model_.points[e.a];
  *b = model_.points[e.b];
  const double za = (pose * *a).z(), zb = (pose * *b).z();
  if (!(za >= kNearZ) && !(zb >= kNearZ)) return false;
  if (za < kNearZ) *a = *a + (*b - *a) * ((kNearZ - za) / (zb - za));
  if (zb < kNearZ) *b = *b + (*a - *b) * ((kNearZ - zb) / (za - zb));
  return true;
}

double ObjectTracker::edge_residual_px(const Pose& pose, const detect::EdgeObservation& o,
                                       int edge) const {
  Vec3 ma, mb;
  if (!in_front(pose, edge, &ma, &mb)) return kBehindPx;  // an observation of nothing seen
  const cv::Point2d a = to_cv(camera_.project(pose * ma));
  const cv::Point2d b = to_cv(camera_.project(pose * mb));
  double ss = 0;
  for (const auto& p : o.points) ss += std::pow(point_line_distance(p, a, b), 2);
  return o.points.empty() ? 0.0 : std::sqrt(ss / static_cast<double>(o.points.size()));
}

// OI with plane constraints (Lu, Hager & Mjolsness 2000's iteration with V_i = I - n n^T): points
// of each model edge, one per edge point found in the image (so that an edge counts by its
// evidence, and a short or half-found edge less than a long one), must lie in the interpretation
// plane of the edge's fitted image line. residual_rms: RMS edge-point distance in pixels.
PoseResult ObjectTracker::refine_on_edges(const Pose& from,
                                          const std::vector<detect::EdgeObservation>& observed,
                                          const std::vector<int>& ids,
                                          const std::vector<ImageLine>& lines) const {
  std::vector<Vec3> points;
  std::vector<Mat3> projectors;
  for (size_t k = 0; k < observed.size(); ++k) {
    Vec3 a, b;  // the part of the edge in front of the camera
    if (!in_front(from, ids[k], &a, &b)) continue;
    const Vec3 nrm = Vec3(lines[k].a.x(), lines[k].a.y(), 1)
                         .cross(Vec3(lines[k].b.x(), lines[k].b.y(), 1))
                         .normalized();
    const Mat3 projector = Mat3::Identity() - nrm * nrm.transpose();
    // Each image point's place along the edge, perspective-correct: image-space share t of the
    // projected edge is object-space share t z_a / ((1 - t) z_b + t z_a).
    const Vec3 qa = from * a, qb = from * b;
    const cv::Point2d pa = to_cv(camera_.project(qa)), pb = to_cv(camera_.project(qb));
    const cv::Point2d ab = pb - pa;
    const double len2 = ab.dot(ab);
    for (const auto& p : observed[k].points) {
      const double t = std::clamp((p - pa).dot(ab) / len2, 0.0, 1.0);
      const double s = t * qa.z() / ((1 - t) * qb.z() + t * qa.z());
      points.push_back(a + s * (b - a));
      projectors.push_back(projector);
    }
  }
  OiOptions options;
  options.max_iterations = kEdgeOiMaxIterations;
  PoseResult result = oi_refine_projectors(points, projectors, from, options);
  // OI never increases its objective (Lu, Hager & Mjolsness 2000 eq. 32): a pose at the iteration
  // cap is still better than the start, and the residual test below decides on it.
  if (result.status == Status::not_converged && result.cam_from_object.is_finite())
    result.status = Status::ok;
  if (result.cam_from_object.is_finite())
    result.residual_rms = edges_rms_px(result.cam_from_object, observed, ids);
  return result;
}

std::optional<Mat6> ObjectTracker::edge_covariance(
    const Pose& pose, const std::vector<detect::EdgeObservation>& observed,
    const std::vector<int>& ids, double min_noise_px, double* noise_px) const {
  if (observed.empty() || observed.size() != ids.size()) return std::nullopt;
  std::vector<Segment3> segments;
  std::vector<std::vector<Vec2>> points;
  for (size_t k = 0; k < observed.size(); ++k) {
    Vec3 a, b;
    if (!in_front(pose, ids[k], &a, &b)) continue;
    segments.push_back({a, b});
    auto& p = points.emplace_back();
    for (const auto& x : observed[k].points)
      p.push_back(camera_.normalized_from_pixel(Vec2(x.x, x.y)));
  }
  const double per_px = camera_.normalized_length(1.0);
  const double sigma =
      std::max(edge_noise_from_residual(pose, segments, points), min_noise_px * per_px);
  if (!std::isfinite(sigma)) return std::nullopt;
  auto c = edge_pose_covariance(pose, segments, points, sigma);
  if (c && noise_px) *noise_px = sigma / per_px;
  return c;
}

// RMS distance (pixels) of all the edge points found to their projected model edges.
double ObjectTracker::edges_rms_px(const Pose& pose,
                                   const std::vector<detect::EdgeObservation>& observed,
                                   const std::vector<int>& ids) const {
  double ss = 0;
  size_t count = 0;
  for (size_t k = 0; k < observed.size(); ++k) {
    const double d = edge_residual_px(pose, observed[k], ids[k]);
    ss += d * d * static_cast<double>(observed[k].points.size());
    count += observed[k].points.size();
  }
  return count > 0 ? std::sqrt(ss / static_cast<double>(count)) : kNaN;
}

// Edges: the visible model edges, projected from the start pose, are observed as image lines;
// OI with plane constraints (refine_on_edges) fits the pose to them. An edge that still lies far
// from its line after the fit (the crease between two printed faces caught a texture edge) is
// dropped and the fit repeated. A second, narrower search from that pose refines it. NLL on the
// same lines (no prior) is the alternative start when the fit is poor, or (edge_pose nll) the
// start every pass.
ObjectTrack ObjectTracker::track_edges(const detect::EdgeImage& image, const TargetState& state,
                                       const Pose& start, double range_px,
                                       DetectionClock& detection) const {
  const Pose& last = *state.last;
  ObjectTrack r;
  r.method = TrackMethod::edges_oi;
  Pose pose = start;
  std::vector<detect::EdgeObservation> observed;
  std::vector<int> ids;
  int samples = 0;
  int passes = 0;  // completed
  bool by_nll = false;  // the last pass's pose came from NLL's linear solution
  for (int pass = 0; pass < 2; ++pass) {
    const double range = pass == 0 ? range_px : std::max(3.0, kSecondPassShare * range_px);
    // With "all", the creases are searched too, but only close to where the start pose puts
    // them (kCreaseRangePx): printed seams run parallel to them a little further away, while
    // the outline alone cannot place a crease where the silhouette runs straight past it.
    const bool creases = tracking_.edges == TrackingOptions::Edges::all;
    detection.run([&] {
      observed = observe(image, pose, range, &ids, &samples, creases, state.faces_seen);
      // Partial visibility: with part of the object outside the image, too few outline edges
      // are left inside it; the creases between the faces still in view (searched close, as
      // with "all") carry the pose until the visible evidence runs out (issue: unlabeled
      // objects, item 2). A frame that has its outline is unchanged.
      if (!creases && static_cast<int>(observed.size()) < kMinEdges)
        observed = observe(image, pose, range, &ids, &samples, true, state.faces_seen);
    });
    auto fit = [&](const Pose& from, bool try_linear, PoseResult* out) {
      std::vector<ObjectLine> object;
      std::vector<ImageLine> lines;
      for (size_t k = 0; k < observed.size(); ++k) {
        const Edge& e = edges_[ids[k]];
        object.push_back({model_.points[e.a], model_.points[e.b]});
        lines.push_back({camera_.normalized_from_pixel(Vec2(observed[k].a.x, observed[k].a.y)),
                         camera_.normalized_from_pixel(Vec2(observed[k].b.x, observed[k].b.y))});
      }
      if (tracking_.edge_pose == TrackingOptions::EdgePose::nll) {
        // Tracked by NLL: the prediction only finds the lines; the pose is NLL's linear solution
        // from them (Ansar & Daniilidis 2003 sec. 2.3; parallel families by their vanishing
        // directions), refined on the edges. Where NLL has no answer (too few directions seen
        // twice), the prediction is refined instead and the row says edges+oi.
        const PoseResult linear =
            object.size() >= kNllMinLines ? nll(object, lines) : PoseResult{};
        if (linear.ok()) {
          *out = refine_on_edges(linear.cam_from_object, observed, ids, lines);
          if (out->ok() && within_motion_gate(last, out->cam_from_object)) return true;
        }
        *out = refine_on_edges(from, observed, ids, lines);
        return false;
      }
      *out = refine_on_edges(from, observed, ids, lines);
      // NLL's own solution as the alternative start, when the prediction's fit is poor.
      if (!try_linear || (out->ok() && out->residual_rms <= kTryLinearAbovePx)) return false;
      // The linear solution from the lines alone, refined the same way, as the alternative.
      const PoseResult linear = nll(object, lines);
      if (!linear.ok()) return false;
      const PoseResult from_linear =
          refine_on_edges(linear.cam_from_object, observed, ids, lines);
      if (from_linear.ok() && out->ok() &&
          from_linear.residual_rms < kLinearBetterShare * out->residual_rms &&
          within_motion_gate(last, from_linear.cam_from_object)) {
        *out = from_linear;
        return true;
      }
      return false;
    };
    if (static_cast<int>(observed.size()) < kMinEdges) break;
    PoseResult refined;
    bool linear = fit(pose, pass == 1, &refined);
    while (refined.ok() && static_cast<int>(observed.size()) > kMinEdges) {
      size_t worst = 0;
      double worst_px = 0;
      for (size_t k = 0; k < observed.size(); ++k) {
        const double d = edge_residual_px(refined.cam_from_object, observed[k], ids[k]);
        if (d > worst_px) {
          worst_px = d;
          worst = k;
        }
      }
      if (worst_px <= kEdgeOutlierPx) break;
      // A crease (printed seams run beside it) goes before the outline it pulls off: the
      // worst crease, if there is one.
      const std::vector<bool> seen = faces_seen(refined.cam_from_object, state.faces_seen);
      if (!is_crease(ids[worst], seen)) {
        double worst_crease_px = -1;
        for (size_t k = 0; k < observed.size(); ++k) {
          if (!is_crease(ids[k], seen)) continue;
          const double d = edge_residual_px(refined.cam_from_object, observed[k], ids[k]);
          if (d > worst_crease_px) {
            worst_crease_px = d;
            worst = k;
          }
        }
      }
      observed.erase(observed.begin() + static_cast<long>(worst));
      ids.erase(ids.begin() + static_cast<long>(worst));
      linear = fit(pose, pass == 1, &refined);
    }
    if (!refined.ok()) break;
    by_nll = linear;
    pose = refined.cam_from_object;
    ++passes;
  }
  r.points = static_cast<int>(observed.size());
  if (passes < 2) return r;
  if (by_nll) r.method = TrackMethod::nll_oi;
  r.rms_px = edges_rms_px(pose, observed, ids);
  size_t found = 0;
  for (const auto& o : observed) found += o.points.size();
  r.coverage = samples > 0 ? static_cast<double>(found) / samples : 0.0;
  if (!(r.rms_px <= tracking_.max_rms_px)) return r;
  r.status = TargetStatus::ok;
  r.cam_from_target = pose;
  r.edges = std::move(observed);
  r.edge_ids = std::move(ids);
  return r;
}

}  // namespace artrack::track
