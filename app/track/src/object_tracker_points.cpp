// ObjectTracker, the point track: corners or spots matched from the prediction by the
// POS deformation (DeMenthon & Davis 1995 sec. 12, 17), refined by OI
// (object_tracker_parts.hpp for the other parts).
#include "artrack/track/object_tracker.hpp"

#include <opencv2/imgproc.hpp>
#include <optional>
#include <utility>

#include "artrack/core/correspondence.hpp"
#include "artrack/core/metrics.hpp"
#include "object_tracker_parts.hpp"

namespace artrack::track {

using namespace tracker_parts;  // the constants and helpers the tracker's files share

namespace {

// Spots on faces followed from a prediction: at least this share of the spots it shows must be
// found (two of a face's twelve pips may be merged with a stray spot or cut by the border).
constexpr double kSpotFoundShare = 0.8;

}  // namespace

// The last good pose predicts where each visible point projects; detected points within the
// gate are the candidates, and the assignment is found by the minimum POS deformation with that
// prior (DeMenthon & Davis 1995 sec. 12, 17), then refined by OI. A fit worse than max_rms_px
// counts as lost.
MatchOptions ObjectTracker::point_match_options() const {
  MatchOptions options;
  options.noise = camera_.normalized_length(tracking_.point_noise_px);
  if (tracking_.facing) options.facing = &*tracking_.facing;
  options.symmetries = tracking_.symmetries;
  return options;
}

ObjectTrack ObjectTracker::track_points(const std::vector<cv::Point2d>& points_px,
                                        const Pose& prediction, const TargetState& state) const {
  // The prediction decides between readings only when it came from a pose the image vouched
  // for; which spot is which is known when the last pose's assignment was decided.
  const bool vouched = state.vouched, assignment_known = state.assignment_known;
  if (spot_faces_) return follow_spot_faces(points_px, prediction, state);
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

// Spots on faces followed from the prediction: the spots it shows take the nearest frame spots
// within the gate, OI refits (SpotFaces::follow). Most of the spots shown must be found, as a
// hidden or merged spot or two is no reason to lose the track, but a pose that explains few of
// the spots it shows is no reading of them.
ObjectTrack ObjectTracker::follow_spot_faces(const std::vector<cv::Point2d>& points_px,
                                             const Pose& prediction, const TargetState& state) const {
  ObjectTrack r;
  r.method = TrackMethod::match_oi;
  const SpotReading s = spot_faces_->follow(camera_, points_px, prediction, tracking_.gate_px,
                                            appear_cos_, point_match_options().oi);
  if (!s.ok) return r;
  r.points = static_cast<int>(s.model_ids.size());
  r.rms_px = s.rms_px;
  if (static_cast<double>(s.model_ids.size()) < kSpotFoundShare * s.expected ||
      !(s.rms_px <= tracking_.max_rms_px))
    return r;
  r.status = TargetStatus::ok;
  r.cam_from_target = s.cam_from_target;
  if (!state.vouched || !state.assignment_known) r.uncertain = r.assignment_open = true;
  if (s.rms_px > kSpotResidualNoises * tracking_.point_noise_px) r.uncertain = true;
  return r;
}

}  // namespace artrack::track
