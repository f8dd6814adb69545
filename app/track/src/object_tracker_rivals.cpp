// ObjectTracker, rival edges: the choice among each observed edge's own line and parallel
// lines beside it, made by the rigid model, the outline's evidence and the edges' memory
// (object_tracker_parts.hpp for the other parts).
#include "artrack/track/object_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "object_tracker_parts.hpp"

namespace artrack::track {

using namespace tracker_parts;  // the constants and helpers the tracker's files share

namespace {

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
// A choice of lines fits when its residual is within this (pixels); at most kMaxLeftOut
// ambiguous edges are left out of a choice.
constexpr double kConsistentFitPx = 0.6;
constexpr int kMaxLeftOut = 2;
// Of two choices the model fits equally, the edges' remembered look must favour one by this
// much (a polarity mismatch counts 1, a contrast ratio r counts |ln r|).
constexpr double kMemoryMargin = 0.5;
// Of rival readings of the edges, the best's confidence must exceed every other's by this to be
// taken on the evidence (ObjectAcquirer::Evidence::confidence; a share of the outline, so rival
// poses whose outlines differ in length compare fairly).
constexpr double kConfidenceMargin = 0.1;
// Two poses that place the model's points within this of each other (mean, pixels) are one.
constexpr double kSamePlacePx = 3;

}  // namespace

// Edges with a rival (issue: no silent wrong poses). An image edge parallel to an observed one,
// a few pixels beside it and about as well supported (a plate under the object, a block beside
// it, a printed border), can take the model edge's place: the moving-edge search keeps the
// strongest step, which need not be the object's. Beside each observed outline edge (from
// kRivalGapPx to kRivalGapPx + edge_range_px away, either side) the image is scanned for a
// parallel step most samples agree on, and a line is fitted there; an edge with such a rival
// is ambiguous, and the choice between its lines is made by the whole model below. Where
// no choice fits, or two fit about as well, the pose is marked uncertain: it may be right, but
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

}  // namespace artrack::track
