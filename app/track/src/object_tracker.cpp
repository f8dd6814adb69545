#include "artrack/track/object_tracker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <utility>

#include "artrack/core/metrics.hpp"
#include "artrack/core/nll.hpp"
#include "artrack/detect/model_file.hpp"
#include "object_tracker_parts.hpp"

namespace artrack::track {

using namespace tracker_parts;  // the constants and helpers the tracker's files share

namespace {

// The largest change accepted from the predicted pose (a motion gate): 15 degrees, and 10 % of
// the distance.
constexpr double kMaxFrameRotationRad = 0.26;
constexpr double kMaxFrameTranslationShare = 0.10;
// The texture is used only in a track the edges vouched for in this many frames in a row: from
// the first vouched frame, a pose the search found on a look-alike held itself there by its own
// texture (docs/TRACKING.md, "Rules and their evidence").
constexpr int kTextureAnchorRun = 3;
// A keyframe's object lies at least this far inside the image (ORB's descriptor patch is 31 px).
constexpr double kKeyframeMarginPx = 16;

}  // namespace

ObjectTracker::ObjectTracker(const detect::TargetModel& model, const TrackingOptions& tracking,
                             const Camera& camera, double assumed_noise_px)
    : model_(model),
      tracking_(tracking),
      camera_(camera),
      assumed_noise_px_(assumed_noise_px),
      appear_cos_(std::cos(tracking.face_appear_deg * M_PI / 180)),
      disappear_cos_(std::cos(tracking.face_disappear_deg * M_PI / 180)),
      options_valid_(tracking.is_valid()) {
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
  if (model.detector != detect::TargetModel::PointDetector::corners && !model.faces.empty())
    spot_faces_.emplace(model, face_normals_, tracking.symmetries);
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

// Long (about 170 lines): the frame's steps (texture, following, relocalization, the whole-frame
// search, the state's update) run in this order and hand each other the frame's result, its
// texture points and the relocalization's time; kept whole while the tracker's split is a move.
ObjectTrack ObjectTracker::track(TargetState& state, const std::vector<cv::Point2d>& points_px,
                                 const cv::Mat* gray) {
  // Options out of range (TrackingOptions::is_valid) are refused as the solvers refuse theirs.
  if (!options_valid_) {
    ObjectTrack refused;
    refused.status = TargetStatus::invalid_input;
    return refused;
  }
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
  // uncertain frames: it added about as many wrong frames as right ones, for an ORB pass on
  // every uncertain frame (docs/TRACKING.md, "Rules and their evidence").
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

}  // namespace artrack::track
