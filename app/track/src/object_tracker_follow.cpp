// ObjectTracker, following from the last pose: the starts (corners, texture, prediction), one
// attempt at a range and a wider second one, the verdict (object_tracker_parts.hpp for the
// other parts).
#include "artrack/track/object_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include "artrack/detect/chessboard.hpp"
#include "object_tracker_parts.hpp"

namespace artrack::track {

using namespace tracker_parts;  // the constants and helpers the tracker's files share

namespace {

// Of two edge poses, the later start replaces the earlier only with this much more coverage.
constexpr double kCoverageMargin = 0.02;
// Beyond the search range, around the projected object, in the smoothed region (pixels).
constexpr double kRegionMarginPx = 12;
// The range of the second attempt at following, as a multiple of the first's.
constexpr double kWideRange = 3;
// A pose is vouched for on at least this many observable outline samples, and with this share
// of its visible edges' samples on image edges (object_acquisition.hpp's support).
constexpr int kMinSupportSamples = 20;
constexpr double kMinEdgeSupport = 0.7;
// The edge range without a velocity, as a multiple of edge_range_px.
constexpr double kNoVelocityRange = 2.0;

}  // namespace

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
          // look-alike's (a plate's rim) while its creases lie on nothing. It costs a few right
          // frames where lighting hides the creases, for many fewer wrong ones (docs/TRACKING.md,
          // "Rules and their evidence").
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
    // drawn with the cube turned the wrong way). On the generated benchmark it gains right
    // frames and loses wrong ones; widening after uncertain poses too gains fewer right frames
    // and adds wrong ones (docs/TRACKING.md, "Rules and their evidence").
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

ObjectAcquirer::Evidence ObjectTracker::pose_evidence(const cv::Mat& gray, const Pose& pose) const {
  if (!acquirer_ || gray.empty()) return {};
  const GradientImage gradient(gray, acquirer_->evidence_region(pose, gray.size()));
  return acquirer_->evidence(gradient, pose);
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

}  // namespace artrack::track
