#include "artrack/core/correspondence.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include "artrack/core/metrics.hpp"
#include "artrack/core/posit.hpp"
#include "planar_correspondence.hpp"

#include "artrack/core/option_checks.hpp"

namespace artrack {

BasisPosit::BasisPosit(const std::array<Vec3, 4>& object) : m0_(object[0]) {
  Mat3 a;
  for (int i = 0; i < 3; ++i) {
    vectors_[i] = object[i + 1] - object[0];
    a.row(i) = vectors_[i].transpose();
  }
  valid_ = std::abs(a.determinant()) > 1e-12 * std::pow(a.norm(), 3);
  b_inverse_ = valid_ ? Mat3(a.inverse()) : Mat3::Zero();
}

// A few POSIT iterations (sec. 10) so that the prediction of the other points is
// perspective-accurate, not just scaled orthographic; G (sec. 12) of the last one.
double BasisPosit::solve(const std::array<Vec2, 4>& image, Pose* pose, double give_up_above) const {
  if (!valid_) return std::numeric_limits<double>::infinity();
  std::array<double, 3> eps{0, 0, 0};
  double g = std::numeric_limits<double>::infinity();
  for (int it = 0; it < 8; ++it) {
    Vec3 xs, ys;
    for (int i = 0; i < 3; ++i) {
      xs(i) = image[i + 1].x() * (1 + eps[i]) - image[0].x();
      ys(i) = image[i + 1].y() * (1 + eps[i]) - image[0].y();
    }
    const Vec3 iv = b_inverse_ * xs, jv = b_inverse_ * ys;
    const double s1 = iv.norm(), s2 = jv.norm();
    if (!(s1 > 0) || !(s2 > 0)) return std::numeric_limits<double>::infinity();
    const double s = (s1 + s2) / 2;
    g = detail::pos_deformation(iv, jv);  // sec. 12
    if (it == 0 && g > give_up_above) return g;
    const Vec3 i_unit = iv / s1, j_unit = jv / s2, k = i_unit.cross(j_unit);
    const double z0 = 1.0 / s;
    for (int i = 0; i < 3; ++i) eps[i] = vectors_[i].dot(k) / z0;
    const Mat3 r = detail::rotation_from_rows(i_unit, j_unit);
    *pose = Pose(r, Vec3(image[0].x(), image[0].y(), 1.0) * z0 - r * m0_);
  }
  return g;
}

namespace {

// Residuals within this factor of the best are "equally good" (then the prior decides).
constexpr double kSimilarResidual = 1.5;
// The second search (match_points): every basis allowed, run when the first found nothing or
// left a residual above this share of the matched points' image spread.
constexpr double kRelaxedBasisDeformation = 1e9;
constexpr double kRecheckResidualShare = 0.03;
constexpr int kRelaxedConfirm = 20;  // assignments confirmed by OI in the second search

struct Candidate {
  std::vector<int> assignment;
  double deformation = std::numeric_limits<double>::infinity();
  // The image residual (normalized RMS) of the assignment at POSIT's pose on all its points
  // (the four-point pose where that fails): the ranking key, and that pose, OI's start.
  double residual = std::numeric_limits<double>::infinity();
  Pose pose;
};

// The four model points spanning the largest volume.
std::array<int, 4> best_basis(std::span<const Vec3> object) {
  const int n = static_cast<int>(object.size());
  std::array<int, 4> best{0, 1, 2, 3};
  double best_volume = -1;
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      for (int c = b + 1; c < n; ++c)
        for (int d = c + 1; d < n; ++d) {
          const double v = std::abs(
              (object[b] - object[a]).cross(object[c] - object[a]).dot(object[d] - object[a]));
          if (v > best_volume) {
            best_volume = v;
            best = {a, b, c, d};
          }
        }
  return best;
}

}  // namespace

bool MatchOptions::is_valid(std::string* why) const {
  using detail::option_fails;
  if (!(gate > 0)) return option_fails(why, "gate", "> 0", gate);
  if (!(confirm >= 1)) return option_fails(why, "confirm", ">= 1", confirm);
  if (!(max_basis_deformation > 0))
    return option_fails(why, "max_basis_deformation", "> 0", max_basis_deformation);
  if (!(budget_ms >= 0)) return option_fails(why, "budget_ms", ">= 0", budget_ms);
  if (!(noise >= 0)) return option_fails(why, "noise", ">= 0", noise);
  if (!(distinct_sigmas > 0)) return option_fails(why, "distinct_sigmas", "> 0", distinct_sigmas);
  if (!(facing == nullptr || facing->allFinite()))
    return option_fails(why, "facing must be a finite direction");
  return true;
}

namespace {

// The problem's own checks, before any search: false with out->pose's status and message set.
bool check_match_inputs(std::span<const Vec3> object, std::span<const Vec2> image,
                        const MatchOptions& options, MatchResult* out) {
  const int n = static_cast<int>(object.size()), m = static_cast<int>(image.size());
  if (!options.is_valid()) {
    out->pose.message = "invalid match options";
    return false;
  }
  if (n < 4) {
    out->pose.status = Status::too_few;
    out->pose.message = "matching needs at least 4 model points";
    return false;
  }
  if (n > kMaxMatchModelPoints || m > kMaxMatchImagePoints) {
    out->pose.message = "matching takes at most 128 model points and 1024 image points";
    return false;
  }
  if (m < n) {
    out->pose.status = Status::too_few;
    out->pose.message = "fewer image points than model points";
    return false;
  }
  for (const Vec3& p : object)
    if (!p.allFinite()) {
      out->pose.message = "object point is not finite (NaN or inf)";
      return false;
    }
  for (const Vec2& p : image)
    if (!p.allFinite()) {
      out->pose.message = "image point is not finite (NaN or inf)";
      return false;
    }
  return true;
}

// DeMenthon & Davis 1995 sec. 12's search over ordered fours of image points for the model's
// basis, each four solved by four-point POSIT and gated by its deformation G; the other model
// points are predicted from the basis pose. Keeps the `confirm` full assignments of lowest
// image residual.
struct BasisSearch {
  BasisSearch(std::span<const Vec3> object_, std::span<const Vec2> image_,
              const MatchOptions& options_, const PositModel& model_,
              const std::vector<std::vector<int>>& allowed_, MatchResult& out_)
      : object(object_),
        image(image_),
        options(options_),
        model(model_),
        allowed(allowed_),
        out(out_),
        n(static_cast<int>(object_.size())),
        used(image_.size(), 0),
        assigned(object_.size()),
        assignment(object_.size(), -1) {}

  std::span<const Vec3> object;
  std::span<const Vec2> image;
  const MatchOptions& options;
  const PositModel& model;
  const std::vector<std::vector<int>>& allowed;
  MatchResult& out;
  int n;

  std::vector<int> others;
  std::vector<Candidate> best;  // the `confirm` lowest-residual full assignments
  std::vector<char> used;
  std::vector<Vec2> assigned;
  std::vector<int> assignment;
  std::vector<int> taken;  // reused across bases: no allocation in the search loop

  // Full assignments are ranked by their image residual at POSIT's pose on all n points, not
  // by G alone: with spurious points inside the object's image many wrong assignments deform
  // the object little, and G can rank the true one below several of them where the residual
  // does not (tests/core/correspondence_test.cpp).
  // Returns POSIT's pose (or the basis pose where POSIT fails) for the next prediction.
  Pose consider(const std::vector<int>& full, const Pose& basis_pose) {
    for (int i = 0; i < n; ++i) assigned[i] = image[full[i]];
    const double g = pos_deformation(model, assigned);
    ++out.assignments_scored;
    if (!std::isfinite(g)) return basis_pose;
    const PoseResult whole = posit(model, assigned, PositOptions{});
    const Pose pose = whole.cam_from_object.is_finite() && all_in_front(whole.cam_from_object, object)
                          ? whole.cam_from_object
                          : basis_pose;
    const double residual = reprojection_rms_normalized(pose, object, assigned);
    if (!std::isfinite(residual)) return pose;
    if (static_cast<int>(best.size()) < options.confirm || residual < best.back().residual) {
      best.push_back({full, g, residual, pose});
      std::sort(best.begin(), best.end(), [](const Candidate& x, const Candidate& y) {
        return x.residual < y.residual;
      });
      if (static_cast<int>(best.size()) > options.confirm) best.pop_back();
    }
    return pose;
  }

  // The non-basis model points, each to the nearest free allowed image point to its projection
  // at `pose` (the basis points stay as they are, marked used); false if one finds none.
  bool predict_others(const Pose& pose) {
    bool complete = true;
    for (int i : others) {
      const Vec3 q = pose * object[i];
      if (!(q.z() > 0)) {
        complete = false;
        break;
      }
      const Vec2 predicted = q.head<2>() / q.z();
      int nearest = -1;
      double nearest_d = std::numeric_limits<double>::infinity();
      for (int j : allowed[i]) {
        if (used[j]) continue;
        const double d = (image[j] - predicted).squaredNorm();
        if (d < nearest_d) {
          nearest_d = d;
          nearest = j;
        }
      }
      if (nearest < 0) {
        complete = false;
        break;
      }
      assignment[i] = nearest;
      used[nearest] = 1;
      taken.push_back(nearest);
    }
    for (int j : taken) used[j] = 0;
    taken.clear();
    return complete;
  }

  // Every ordered four of allowed, distinct image points for the basis, until max_bases or
  // the budget runs out: returns true when it gave up.
  template <class Clock>
  bool run(const std::array<int, 4>& basis, const Clock& elapsed_ms) {
    const BasisPosit four(
        {object[basis[0]], object[basis[1]], object[basis[2]], object[basis[3]]});
    for (int i = 0; i < n; ++i)
      if (std::find(basis.begin(), basis.end(), i) == basis.end()) others.push_back(i);
    taken.reserve(n);
    bool gave_up = false;
    for (int j0 : allowed[basis[0]]) {
      used[j0] = 1;
      for (int j1 : allowed[basis[1]]) {
        if (used[j1]) continue;
        used[j1] = 1;
        for (int j2 : allowed[basis[2]]) {
          if (used[j2]) continue;
          used[j2] = 1;
          for (int j3 : allowed[basis[3]]) {
            if (used[j3]) continue;
            if (++out.bases_tried > options.max_bases ||
                (options.budget_ms > 0 && out.bases_tried % 256 == 0 &&
                 elapsed_ms() > options.budget_ms)) {
              gave_up = true;
              break;
            }
            Pose pose;
            const double g = four.solve({image[j0], image[j1], image[j2], image[j3]}, &pose);
            if (!(g <= options.max_basis_deformation)) continue;
            // Predict the other model points; each takes the nearest free allowed image point.
            // The four-point pose is only as good as four noisy points allow, so the prediction
            // is made again from POSIT on the whole assignment, and a changed assignment is
            // scored too (with noise and spurious points nearby, the basis pose alone can send
            // the true assignment's other points to their neighbours).
            used[j3] = 1;
            std::fill(assignment.begin(), assignment.end(), -1);
            assignment[basis[0]] = j0;
            assignment[basis[1]] = j1;
            assignment[basis[2]] = j2;
            assignment[basis[3]] = j3;
            if (predict_others(pose)) {
              const Pose whole = consider(assignment, pose);
              const std::vector<int> first = assignment;
              if (predict_others(whole) && assignment != first) consider(assignment, whole);
            }
            used[j3] = 0;
          }
          used[j2] = 0;
          if (gave_up) break;
        }
        used[j1] = 0;
        if (gave_up) break;
      }
      used[j0] = 0;
      if (gave_up) break;
    }
    return gave_up;
  }
};

// Confirm by the image residual of POSIT refined by OI. With a prior, a symmetric object can
// offer several assignments that explain the image equally well: among those within
// kSimilarResidual of the best, the one closest to the prior's prediction wins (sec. 17:
// "a combination of the deformation measure ... and the difference from the previous pose").
void confirm_best(std::span<const Vec3> object, std::span<const Vec2> image,
                  const MatchOptions& options, const PositModel& model,
                  const std::vector<Candidate>& best, MatchResult* out) {
  const int n = static_cast<int>(object.size());
  std::vector<Vec2> assigned(n);
  struct Confirmed {
    PoseResult pose;
    const Candidate* candidate;
    double prior_cost;
  };
  std::vector<Confirmed> confirmed;
  for (const Candidate& c : best) {
    for (int i = 0; i < n; ++i) assigned[i] = image[c.assignment[i]];
    PositOptions posit_options;
    if (options.prior) posit_options.warm_start = options.prior;
    // POSIT on all n points; where it fails (it can on noisy, deep objects: DeMenthon & Davis 1995
    // sec. 14), the four-point basis pose the assignment came from.
    const PoseResult start = posit(model, assigned, posit_options);
    const Pose& from = start.ok() ? start.cam_from_object : c.pose;
    if (!from.is_finite()) continue;
    const PoseResult refined = oi_refine(object, assigned, from, options.oi);
    if (!refined.ok()) continue;
    double prior_cost = 0;
    if (options.prior)
      for (int i = 0; i < n; ++i) {
        const Vec3 q = *options.prior * object[i];
        prior_cost += (assigned[i] - q.head<2>() / q.z()).squaredNorm();
      }
    confirmed.push_back({refined, &c, prior_cost});
  }
  const Confirmed* chosen = nullptr;
  for (const Confirmed& c : confirmed)
    if (!chosen || c.pose.residual_rms < chosen->pose.residual_rms) chosen = &c;
  if (chosen && options.prior) {
    const double limit = kSimilarResidual * chosen->pose.residual_rms;
    for (const Confirmed& c : confirmed)
      if (c.pose.residual_rms <= limit && c.prior_cost < chosen->prior_cost) chosen = &c;
  }
  if (chosen) {
    out->pose = chosen->pose;
    out->pose.deformation = chosen->candidate->deformation;
    out->assignment = chosen->candidate->assignment;
    out->deformation = chosen->candidate->deformation;
  }
}

// The steps: the checks, coplanar models to their own search, the gate lists, the search over
// bases (BasisSearch), the confirmation of its best (confirm_best).
MatchResult search(std::span<const Vec3> object, std::span<const Vec2> image,
                   const MatchOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed_ms = [&] {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
        .count();
  };
  MatchResult out;
  if (!check_match_inputs(object, image, options, &out)) return out;
  const int n = static_cast<int>(object.size()), m = static_cast<int>(image.size());
  const GeometryInfo info = classify_points(object);
  if (info.geometry == PointGeometry::coplanar) return detail::match_coplanar(object, image, options, info);
  if (info.geometry != PointGeometry::general) {
    out.pose.status = Status::degenerate;
    out.pose.message = "matching needs model points that are not all on one line";
    return out;
  }
  const PositModel model = PositModel::build(object);

  // Gate lists: the image points each model point may take (all of them without a prior).
  std::vector<std::vector<int>> allowed = detail::gate_lists(object, image, options);
  if (!options.prior)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) allowed[i].push_back(j);

  BasisSearch bases(object, image, options, model, allowed, out);
  const bool gave_up = bases.run(best_basis(object), elapsed_ms);
  out.exhausted = gave_up;
  if (bases.best.empty()) {
    out.search_ms = elapsed_ms();
    out.pose.status = gave_up ? Status::not_converged : Status::degenerate;
    out.pose.message = gave_up ? "correspondence search exceeded max_bases"
                               : "no assignment of the image points fits the model";
    return out;
  }
  confirm_best(object, image, options, model, bases.best, &out);
  if (out.assignment.empty()) {
    out.pose.status = Status::not_converged;
    out.pose.message = "no candidate assignment gave a valid pose";
  }
  out.search_ms = elapsed_ms();
  return out;
}

}  // namespace

namespace {

// The search, and for the general (POSIT) search without a prior the same chance count as the
// coplanar one's: a reading that chance explains as well is ambiguous, not vouched for.
MatchResult search_and_count(std::span<const Vec3> object, std::span<const Vec2> image,
                             const MatchOptions& options) {
  MatchResult out = search(object, image, options);
  if (out.pose.ok() && !options.prior && !std::isfinite(out.false_alarms)) {
    out.false_alarms = detail::false_alarms(object, image, out.pose.cam_from_object,
                                            out.assignment, options.noise, out.bases_tried);
    if (!(out.false_alarms < 1)) out.ambiguous = true;
  }
  return out;
}

}  // namespace

MatchResult match_points(std::span<const Vec3> object, std::span<const Vec2> image,
                         const MatchOptions& options) {
  MatchResult out = search_and_count(object, image, options);
  // On a small object a pixel of noise can deform the true basis beyond the threshold; then the
  // search confirms nothing, or a wrong assignment that leaves a residual no right one does
  // at that noise (wrong answers leave several times the residual of right ones). In both
  // cases the search runs once more with every basis allowed (costlier) and the lower
  // residual wins.
  const bool nothing_fitted = out.pose.status == Status::not_converged ||
                              out.pose.status == Status::degenerate;
  // With a prior (tracking) the gates already keep the search local and the tracker judges the
  // fit itself: only a search without one is repeated for a suspicious residual.
  bool suspicious = false;
  if (out.pose.ok() && options.prior == nullptr) {
    Vec2 mean = Vec2::Zero();
    for (int j : out.assignment) mean += image[j] / static_cast<double>(out.assignment.size());
    double spread = 0;
    for (int j : out.assignment)
      spread += (image[j] - mean).squaredNorm() / static_cast<double>(out.assignment.size());
    suspicious = out.pose.residual_rms > kRecheckResidualShare * std::sqrt(spread);
  }
  if (((!out.pose.ok() && nothing_fitted) || suspicious) && !out.exhausted &&
      options.max_basis_deformation < kRelaxedBasisDeformation && options.is_valid()) {
    MatchOptions relaxed = options;
    relaxed.max_basis_deformation = kRelaxedBasisDeformation;
    relaxed.confirm = std::max(options.confirm, kRelaxedConfirm);
    if (relaxed.budget_ms > 0) relaxed.budget_ms = std::max(1e-3, options.budget_ms - out.search_ms);
    MatchResult again = search_and_count(object, image, relaxed);
    again.bases_tried += out.bases_tried;
    again.assignments_scored += out.assignments_scored;
    again.search_ms += out.search_ms;
    if (again.pose.ok() && (!out.pose.ok() || again.pose.residual_rms < out.pose.residual_rms))
      return again;
  }
  return out;
}

}  // namespace artrack
