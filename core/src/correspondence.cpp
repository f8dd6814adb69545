#include "artrack/core/correspondence.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "artrack/core/posit.hpp"

namespace artrack {

namespace {

// Residuals within this factor of the best are "equally good" (then the prior decides).
constexpr double kSimilarResidual = 1.5;

struct Candidate {
  std::vector<int> assignment;
  double deformation = std::numeric_limits<double>::infinity();
};

// POSIT on exactly four points (basis b[0] reference): the 3x3 A is inverted once per basis.
struct FourPointPosit {
  Mat3 b_inverse;  // inverse of A (rows M0Mi)
  Vec3 m0;
  std::array<Vec3, 3> vectors;

  // Returns G and fills the pose; a few POSIT iterations (sec. 10) so that the prediction of
  // the other points is perspective-accurate, not just scaled orthographic.
  double solve(const std::array<Vec2, 4>& image, Pose& pose) const {
    std::array<double, 3> eps{0, 0, 0};
    double g = std::numeric_limits<double>::infinity();
    for (int it = 0; it < 8; ++it) {
      Vec3 xs, ys;
      for (int i = 0; i < 3; ++i) {
        xs(i) = image[i + 1].x() * (1 + eps[i]) - image[0].x();
        ys(i) = image[i + 1].y() * (1 + eps[i]) - image[0].y();
      }
      const Vec3 iv = b_inverse * xs, jv = b_inverse * ys;
      const double s1 = iv.norm(), s2 = jv.norm();
      if (!(s1 > 0) || !(s2 > 0)) return std::numeric_limits<double>::infinity();
      const double s = (s1 + s2) / 2;
      g = detail::pos_deformation(iv, jv);  // sec. 12
      const Vec3 i_unit = iv / s1, j_unit = jv / s2, k = i_unit.cross(j_unit);
      const double z0 = 1.0 / s;
      for (int i = 0; i < 3; ++i) eps[i] = vectors[i].dot(k) / z0;
      const Mat3 r = detail::rotation_from_rows(i_unit, j_unit);
      pose = Pose(r, Vec3(image[0].x(), image[0].y(), 1.0) * z0 - r * m0);
    }
    return g;
  }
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

MatchResult match_points(std::span<const Vec3> object, std::span<const Vec2> image,
                         const MatchOptions& options) {
  MatchResult out;
  const int n = static_cast<int>(object.size()), m = static_cast<int>(image.size());
  if (!options.is_valid()) {
    out.pose.message = "invalid match options";
    return out;
  }
  if (n < 4) {
    out.pose.status = Status::too_few;
    out.pose.message = "matching needs at least 4 model points";
    return out;
  }
  if (n > kMaxMatchModelPoints || m > kMaxMatchImagePoints) {
    out.pose.message = "matching takes at most 64 model points and 256 image points";
    return out;
  }
  if (m < n) {
    out.pose.status = Status::too_few;
    out.pose.message = "fewer image points than model points";
    return out;
  }
  for (const Vec3& p : object)
    if (!p.allFinite()) {
      out.pose.message = "object point is not finite (NaN or inf)";
      return out;
    }
  for (const Vec2& p : image)
    if (!p.allFinite()) {
      out.pose.message = "image point is not finite (NaN or inf)";
      return out;
    }
  const GeometryInfo info = classify_points(object);
  if (info.geometry != PointGeometry::general) {
    out.pose.status = Status::degenerate;
    out.pose.message =
        "matching by POS deformation needs non-coplanar model points (sec. 12 uses POS)";
    return out;
  }
  const PositModel model = PositModel::build(object);

  // Gate lists: the image points each model point may take.
  std::vector<std::vector<int>> allowed(n);
  if (options.prior) {
    for (int i = 0; i < n; ++i) {
      const Vec3 q = *options.prior * object[i];
      if (!(q.z() > 0)) continue;
      const Vec2 predicted = q.head<2>() / q.z();
      for (int j = 0; j < m; ++j)
        if ((image[j] - predicted).norm() <= options.gate) allowed[i].push_back(j);
    }
  } else {
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) allowed[i].push_back(j);
  }

  const std::array<int, 4> basis = best_basis(object);
  FourPointPosit four;
  four.m0 = object[basis[0]];
  Mat3 a;
  for (int i = 0; i < 3; ++i) {
    four.vectors[i] = object[basis[i + 1]] - object[basis[0]];
    a.row(i) = four.vectors[i].transpose();
  }
  four.b_inverse = a.inverse();
  std::vector<int> others;
  for (int i = 0; i < n; ++i)
    if (std::find(basis.begin(), basis.end(), i) == basis.end()) others.push_back(i);

  std::vector<Candidate> best;  // the `confirm` lowest-G full assignments
  std::vector<char> used(m, 0);
  std::vector<Vec2> assigned(n);
  std::vector<int> assignment(n, -1);
  std::vector<int> taken;  // reused across bases: no allocation in the search loop
  taken.reserve(n);
  auto consider = [&](const std::vector<int>& full) {
    for (int i = 0; i < n; ++i) assigned[i] = image[full[i]];
    const double g = pos_deformation(model, assigned);
    ++out.assignments_scored;
    if (!std::isfinite(g)) return;
    if (static_cast<int>(best.size()) < options.confirm || g < best.back().deformation) {
      best.push_back({full, g});
      std::sort(best.begin(), best.end(), [](const Candidate& x, const Candidate& y) {
        return x.deformation < y.deformation;
      });
      if (static_cast<int>(best.size()) > options.confirm) best.pop_back();
    }
  };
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
          if (++out.bases_tried > options.max_bases) {
            gave_up = true;
            break;
          }
          Pose pose;
          const double g = four.solve({image[j0], image[j1], image[j2], image[j3]}, pose);
          if (!(g <= options.max_basis_deformation)) continue;
          // Predict the other model points; each takes the nearest free allowed image point.
          used[j3] = 1;
          std::fill(assignment.begin(), assignment.end(), -1);
          assignment[basis[0]] = j0;
          assignment[basis[1]] = j1;
          assignment[basis[2]] = j2;
          assignment[basis[3]] = j3;
          taken.clear();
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
          used[j3] = 0;
          if (complete) consider(assignment);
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
  if (best.empty()) {
    out.pose.status = gave_up ? Status::not_converged : Status::degenerate;
    out.pose.message = gave_up ? "correspondence search exceeded max_bases"
                               : "no assignment of the image points fits the model";
    return out;
  }
  // Confirm by the image residual of POSIT refined by OI. With a prior, a symmetric object can
  // offer several assignments that explain the image equally well: among those within
  // kSimilarResidual of the best, the one closest to the prior's prediction wins (sec. 17:
  // "a combination of the deformation measure ... and the difference from the previous pose").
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
    const PoseResult start = posit(model, assigned, posit_options);
    if (!start.cam_from_object.is_finite()) continue;
    const PoseResult refined = oi_refine(object, assigned, start.cam_from_object, options.oi);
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
    out.pose = chosen->pose;
    out.pose.deformation = chosen->candidate->deformation;
    out.assignment = chosen->candidate->assignment;
    out.deformation = chosen->candidate->deformation;
  }
  if (out.assignment.empty()) {
    out.pose.status = Status::not_converged;
    out.pose.message = "no candidate assignment gave a valid pose";
  }
  return out;
}

}  // namespace artrack
