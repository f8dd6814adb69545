// ObjectTracker, the whole-frame search (object_acquisition.hpp) and its confirmation on the
// image, and for bare point sets the correspondence search over the frame's points
// (object_tracker_parts.hpp for the other parts).
#include "artrack/track/object_tracker.hpp"

#include <algorithm>
#include <chrono>
#include <optional>
#include <utility>

#include "artrack/core/correspondence.hpp"
#include "artrack/core/metrics.hpp"
#include "artrack/detect/chessboard.hpp"
#include "object_tracker_parts.hpp"

namespace artrack::track {

using namespace tracker_parts;  // the constants and helpers the tracker's files share

namespace {

// The whole-frame search: corners taken from the frame, hypotheses refined on the image, the
// share of the refined pose's visible edge samples that must lie on image edges for it to be
// taken, and "about as well supported" (of the best's supported samples).
constexpr int kSearchCorners = 250;
constexpr int kRefinedHypotheses = 4;
// The whole-frame search's share of its budget (the rest confirms its best hypotheses).
constexpr double kSearchShare = 0.7;
// Before any confirmation has been timed, one is taken to cost this share of the budget.
constexpr double kFirstConfirmationShare = 0.15;
// Confirmed hypotheses explaining at least this share of the best's outline are near it.
constexpr double kNearBestExplained = 0.9;
constexpr double kConfirmSupport = 0.75;
constexpr double kConfirmInView = 0.7;
constexpr double kMaxOverrun = 0.15;
// Hypotheses with this share of the best's supported samples are about as well supported as
// it (after a loss, those closest to the last pose among them are confirmed first).
constexpr double kNearBestSupport = 0.9;
// Blob models: the frame's points searched by the correspondence search (its time is the
// budget's, TrackingOptions::search_budget_ms): at most core's limit, the strongest first.
constexpr size_t kMaxSearchPoints = kMaxMatchImagePoints;
// A track whose spots were told apart at most this many frames ago still chooses among the
// readings of the whole-frame search by that frame's pose.
constexpr int kVouchedMisses = 5;
// The least budget a search is given after a relocalization spent the rest (wall clock).
constexpr double kMinLeftMs = 0.5;
// The frame size the search budget is stated for.
constexpr double kBudgetPixels = 640.0 * 480.0;

}  // namespace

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
// Long (about 140 lines): the budget's three clocks (the search's end, the confirmations' end,
// the longest confirmation) are shared by the basis search and the confirmations after it.
ObjectTrack ObjectTracker::acquire(const TargetState& state, long* cursor,
                                   const std::vector<cv::Point2d>& points_px, const cv::Mat* gray,
                                   DetectionClock& detection, double spent_ms) const {
  // Spots on faces (a die) are searched among the frame's spots by their faces, never by edges.
  if (spot_faces_) {
    if (points_px.empty()) return {};
    return acquire_points(points_px, gray != nullptr ? gray->size() : cv::Size(), state);
  }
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
  if (spot_faces_) return acquire_spot_faces(points_px, frame, state);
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

// Spots on faces (spot_faces.hpp): one face of each orbit under the declared symmetries matched
// among the frame's spots, each reading extended to the other faces its pose shows. Readings
// that are symmetric images of each other are one answer (the pose is defined up to the
// symmetries: Hodan et al. 2016 sec. 2); of its images, the one nearest the last vouched pose
// is reported, so that the representative drawn stays the same from frame to frame.
ObjectTrack ObjectTracker::acquire_spot_faces(const std::vector<cv::Point2d>& points_px,
                                              cv::Size frame, const TargetState& state) const {
  ObjectTrack out;
  out.method = TrackMethod::match_oi;
  out.searched = true;
  MatchOptions options = point_match_options();
  options.max_bases = tracking_.search_max_bases;
  options.budget_ms = tracking_.search_budget_ms *
                      (frame.area() > 0 ? static_cast<double>(frame.area()) / kBudgetPixels : 1.0);
  const SpotReading s = spot_faces_->search(camera_, points_px, options, tracking_.gate_px, appear_cos_);
  out.search.exhausted = s.exhausted;
  if (!s.ok) return out;
  out.uncertain = out.assignment_open = s.ambiguous;
  Pose pose = s.cam_from_target;
  if (state.vouched_pose) {
    const Mat3& last = state.vouched_pose->rotation;
    for (const Pose& sym : tracking_.symmetries) {
      const Pose image = s.cam_from_target * sym;
      if (rotation_error_rad(last, image.rotation) < rotation_error_rad(last, pose.rotation)) pose = image;
    }
  }
  out.rms_px = s.rms_px;
  out.points = static_cast<int>(s.model_ids.size());
  if (!(out.rms_px <= tracking_.max_rms_px)) return out;
  if (out.rms_px > kSpotResidualNoises * tracking_.point_noise_px) out.uncertain = true;
  out.status = TargetStatus::ok;
  out.cam_from_target = pose;
  out.found_by_search = true;
  return out;
}

}  // namespace artrack::track
