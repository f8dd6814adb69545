// ObjectTracker, the edge fit: visible model edges observed as image lines around a pose, OI
// with plane constraints (Lu, Hager & Mjolsness 2000) and NLL (Ansar & Daniilidis 2003) on
// them, their residuals and covariance (object_tracker_parts.hpp for the other parts).
#include "artrack/track/object_tracker.hpp"

#include <algorithm>
#include <cmath>

#include "artrack/core/nll.hpp"
#include "artrack/core/oi.hpp"
#include "object_tracker_parts.hpp"

namespace artrack::track {

using namespace tracker_parts;  // the constants and helpers the tracker's files share

namespace {

// Edges shorter than this in the image are not searched (too few samples to fit a line).
constexpr double kMinEdgeLengthPx = 20;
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
// The residual of an observed edge that is wholly behind the near plane at a pose (dropped).
constexpr double kBehindPx = 1e6;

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


}  // namespace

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
  // Multiple-hypothesis moving edges (track_edges says why): the nearest of several lines.
  options.nearest = tracking_.edge_hypotheses > 1;
  options.max_lines = tracking_.edge_hypotheses;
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
// Long (about 130 lines): the passes, the fit and the outlier loop share the observations, their
// edge ids and the pose so far; split, each part would take and return all three.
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
  // Multiple-hypothesis moving edges (Vacchetti, Lepetit & Fua 2004, sec. 3): with
  // edge_hypotheses > 1 each edge keeps several lines, and each pass takes the one nearest the
  // edge's projection at the pose so far, not the best supported. The fit then moves towards the
  // object's edges near the start rather than onto a stronger background edge that crosses or
  // runs beside the outline within the range, which from a start a few pixels off pulled the
  // whole fit 7-42 px away (docs/TRACKING.md, "Where the frames go"). The choice is remade at
  // the refined pose (a second pass at the full range: the nearest lines of a better pose are
  // more often the object's), then the narrow pass refines. One hypothesis: the best-supported
  // line and two passes, the tracker before.
  const bool hypotheses = tracking_.edge_hypotheses > 1;
  const int last_pass = hypotheses ? 2 : 1;
  for (int pass = 0; pass <= last_pass; ++pass) {
    const double range = pass < last_pass ? range_px : std::max(3.0, kSecondPassShare * range_px);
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
    bool linear = fit(pose, pass == last_pass, &refined);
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
      linear = fit(pose, pass == last_pass, &refined);
    }
    if (!refined.ok()) break;
    by_nll = linear;
    pose = refined.cam_from_object;
    ++passes;
  }
  r.points = static_cast<int>(observed.size());
  if (passes <= last_pass) return r;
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
