// Correspondence for coplanar model points (a flat dot target): DeMenthon & Davis 1995's
// minimum-deformation search (sec. 12, sec. 17) with a homography basis in place of POSIT's
// (BasisPlanar), the planar pose's two minima in the confirmation, and the readings the image
// cannot tell apart reported as rivals. correspondence.hpp describes the whole.
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include "artrack/core/correspondence.hpp"
#include "artrack/core/metrics.hpp"
#include "artrack/core/planar.hpp"
#include "artrack/core/symmetry.hpp"
#include "homography.hpp"
#include "planar_correspondence.hpp"

namespace artrack {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The projective map taking the unit square's corners (0,0), (1,0), (1,1), (0,1) to p[0..3]
// (Heckbert 1989, sec. 2.2.3). False when three of the points are collinear.
bool square_to_quad(const std::array<Vec2, 4>& p, Mat3* m) {
  const double dx1 = p[1].x() - p[2].x(), dx2 = p[3].x() - p[2].x(),
               dx3 = p[0].x() - p[1].x() + p[2].x() - p[3].x();
  const double dy1 = p[1].y() - p[2].y(), dy2 = p[3].y() - p[2].y(),
               dy3 = p[0].y() - p[1].y() + p[2].y() - p[3].y();
  const double det = dx1 * dy2 - dx2 * dy1;
  if (!(std::abs(det) > 0)) return false;
  const double g = (dx3 * dy2 - dx2 * dy3) / det, h = (dx1 * dy3 - dx3 * dy1) / det;
  *m << p[1].x() - p[0].x() + g * p[1].x(), p[3].x() - p[0].x() + h * p[3].x(), p[0].x(),
      p[1].y() - p[0].y() + g * p[1].y(), p[3].y() - p[0].y() + h * p[3].y(), p[0].y(), g, h,
      1.0;
  return m->allFinite();
}

// Twice the signed area of the triangle a, b, c.
double signed_area2(const Vec2& a, const Vec2& b, const Vec2& c) {
  const Vec2 u = b - a, v = c - a;
  return u.x() * v.y() - u.y() * v.x();
}

// How far four plane points are from having three collinear: the smallest of their four
// triangles' areas over the square of their largest distance (0 for a degenerate quadruple).
double quad_condition(const std::array<Vec2, 4>& q) {
  double diameter2 = 0;
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) diameter2 = std::max(diameter2, (q[a] - q[b]).squaredNorm());
  if (!(diameter2 > 0)) return 0;
  double smallest = kInf;
  for (int skip = 0; skip < 4; ++skip) {
    std::array<Vec2, 3> t;
    int k = 0;
    for (int i = 0; i < 4; ++i)
      if (i != skip) t[k++] = q[i];
    smallest = std::min(smallest, std::abs(signed_area2(t[0], t[1], t[2])) / 2);
  }
  return smallest / diameter2;
}

// The plane frame of coplanar points: origin at `origin`, x along `toward - origin`, z the
// normal; rows of the rotation are the axes.
Pose plane_frame(const Vec3& origin, const Vec3& toward, const Vec3& normal) {
  const Vec3 z = normal.normalized();
  Vec3 x = toward - origin;
  x = (x - x.dot(z) * z).normalized();
  Mat3 r;
  r.row(0) = x.transpose();
  r.row(1) = z.cross(x).transpose();
  r.row(2) = z.transpose();
  return Pose(r, -r * origin);
}

}  // namespace

BasisPlanar::BasisPlanar(const std::array<Vec3, 4>& object) {
  Vec3 normal = Vec3::Zero();
  for (int i = 1; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) {
      const Vec3 c = (object[i] - object[0]).cross(object[j] - object[0]);
      if (c.squaredNorm() > normal.squaredNorm()) normal = c;
    }
  if (!(normal.squaredNorm() > 0) || !normal.allFinite()) return;
  plane_from_object_ = plane_frame(object[0], object[1], normal);
  std::array<Vec2, 4> q;
  double off_plane = 0, scale = 0;
  for (int i = 0; i < 4; ++i) {
    const Vec3 p = plane_from_object_ * object[i];
    q[i] = p.head<2>();
    off_plane = std::max(off_plane, std::abs(p.z()));
    scale = std::max(scale, q[i].norm());
  }
  Mat3 square_to_model;
  if (off_plane > 1e-6 * scale || quad_condition(q) < 1e-6 || !square_to_quad(q, &square_to_model))
    return;
  square_from_plane_ = square_to_model.inverse();
  plane_points_ = q;
  valid_ = square_from_plane_.allFinite();
}

bool BasisPlanar::homography(const std::array<Vec2, 4>& image, Mat3* h) const {
  if (!valid_) return false;
  Mat3 square_to_image;
  if (!square_to_quad(image, &square_to_image)) return false;
  *h = square_to_image * square_from_plane_;
  // Every basis point in front of the camera: its homogeneous w (its depth, up to the common
  // scale) of one sign, made positive.
  int positive = 0;
  for (const Vec2& q : plane_points_) positive += h->row(2).dot(Vec3(q.x(), q.y(), 1.0)) > 0;
  if (positive != 0 && positive != 4) return false;
  if (positive == 0) *h = -*h;
  return h->allFinite();
}

double BasisPlanar::solve(const std::array<Vec2, 4>& image, Pose* pose,
                          double give_up_above) const {
  Mat3 h;
  if (!homography(image, &h)) return kInf;
  const Vec3 h1 = h.col(0), h2 = h.col(1);
  const double s1 = h1.norm(), s2 = h2.norm(), s = (s1 + s2) / 2;
  if (!(s > 0)) return kInf;
  // Sec. 12's G on the images of the plane's axes (lambda r1, lambda r2).
  const double g = (std::abs(h1.dot(h2)) + std::abs(s1 * s1 - s2 * s2)) / (s * s);
  if (!(g <= give_up_above)) return g;
  Mat3 m;
  m.col(0) = h1 / s;
  m.col(1) = h2 / s;
  m.col(2) = h1.cross(h2) / (s * s);
  const Pose cam_from_plane(nearest_rotation(m), h.col(2) / s);
  *pose = cam_from_plane * plane_from_object_;
  return g;
}

namespace {

using Clock = std::chrono::steady_clock;

// Rounds of the neighbourhood search: each image point's K nearest others are its basis's
// candidate partners, K widened round by round (the last round takes every point).
constexpr std::array<int, 6> kNeighbourRounds = {5, 8, 12, 16, 24, 1 << 30};
// How far (a share of the first three basis points' image size) the fourth may lie from where
// an affine map of the three puts it: perspective moves it by about the basis's depth spread
// over its distance, times its image size; this allows a spread of half the distance.
constexpr double kAffineShare = 0.5;
// Rendered plates among 80-100 spurious points put their basis partners up to 16th nearest
// (spurious points and the target's other points in between).
constexpr int kEarlyExitNeighbours = 16;
// A compact basis is taken when its quad_condition is at least this (a right triangle's corner
// and a point well off its hypotenuse give about 0.1; three nearly collinear points, under 0.01).
constexpr double kMinBasisCondition = 0.02;
// A hypothesis whose first predicted point finds no image point within this share of its
// basis's image size is dropped before the rest are predicted: a pruning for speed only (a true
// basis predicts its neighbours within a few noise widths, far inside this).
constexpr double kFirstPredictionShare = 0.5;
// With the noise known, the first kCheckedPredictions predictions must land within
// kPredictionSigmas amplified noise widths of an image point (see `tolerance` below).
constexpr size_t kCheckedPredictions = 2;
constexpr double kPredictionSigmas = 4;
// Readings whose rotations are this close (radians) and whose assignments agree are one.
constexpr double kSameReadingRad = 0.5 * M_PI / 180;
// Without a noise level, residuals within this factor of the best are "equally good".
constexpr double kSimilarResidual = 1.5;
// The symmetry probe's share of a timed search's budget (milliseconds): its points are the
// target's alone; with less than kMinProbeMs left it is not run (and the reading is not vouched
// for). The confirmation's share of the budget.
constexpr double kProbeBudgetMs = 5, kMinProbeMs = 1;
constexpr double kConfirmBudgetMs = 3;
// Budget checks every this many bases.
constexpr long kClockEvery = 256;

// Image points in a uniform grid, for the nearest free point to a prediction.
class PointGrid {
 public:
  explicit PointGrid(std::span<const Vec2> points) : points_(points) {
    lo_ = Vec2::Constant(kInf);
    Vec2 hi = Vec2::Constant(-kInf);
    for (const Vec2& p : points) {
      lo_ = lo_.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const Vec2 extent = (hi - lo_).cwiseMax(Vec2::Constant(1e-9));
    const double cell =
        std::sqrt(extent.x() * extent.y() / static_cast<double>(std::max<size_t>(1, points.size())));
    cell_ = std::max({cell, extent.x() / 256, extent.y() / 256, 1e-9});
    cols_ = static_cast<int>(extent.x() / cell_) + 1;
    rows_ = static_cast<int>(extent.y() / cell_) + 1;
    start_.assign(static_cast<size_t>(cols_) * rows_ + 1, 0);
    for (const Vec2& p : points) ++start_[index(p) + 1];
    for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    entries_.resize(points.size());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (size_t j = 0; j < points.size(); ++j) entries_[fill[index(points[j])]++] = static_cast<int>(j);
  }
  // The nearest point with used[j] == 0 within sqrt(max_d2) (-1 if none), and its squared
  // distance.
  int nearest(const Vec2& p, const std::vector<char>& used, double* d2,
              double max_d2 = kInf) const {
    const int cx = std::clamp(static_cast<int>((p.x() - lo_.x()) / cell_), 0, cols_ - 1);
    const int cy = std::clamp(static_cast<int>((p.y() - lo_.y()) / cell_), 0, rows_ - 1);
    // Outside the grid the clamped cell's ring 0 is as far as the point's own distance to it.
    const double outside = std::max({lo_.x() - p.x(), p.x() - (lo_.x() + cols_ * cell_),
                                     lo_.y() - p.y(), p.y() - (lo_.y() + rows_ * cell_), 0.0});
    int best = -1;
    double best_d2 = max_d2;
    const int max_ring = std::max(cols_, rows_);
    for (int ring = 0; ring <= max_ring; ++ring) {
      // Every point in a ring r cell is at least (r - 1) cells away.
      const double reach = outside + (ring - 1) * cell_;
      if (ring > 0 && reach > 0 && reach * reach > best_d2) break;
      for (int y = cy - ring; y <= cy + ring; ++y) {
        if (y < 0 || y >= rows_) continue;
        const bool edge_row = y == cy - ring || y == cy + ring;
        for (int x = cx - ring; x <= cx + ring; x += (edge_row ? 1 : 2 * ring)) {
          if (x >= 0 && x < cols_) {
            const int c = y * cols_ + x;
            for (int k = start_[c]; k < start_[c + 1]; ++k) {
              const int j = entries_[k];
              if (used[j]) continue;
              const double d = (points_[j] - p).squaredNorm();
              if (d < best_d2) {
                best_d2 = d;
                best = j;
              }
            }
          }
          if (ring == 0) break;
        }
      }
    }
    *d2 = best_d2;
    return best;
  }

 private:
  int index(const Vec2& p) const {
    const int x = std::clamp(static_cast<int>((p.x() - lo_.x()) / cell_), 0, cols_ - 1);
    const int y = std::clamp(static_cast<int>((p.y() - lo_.y()) / cell_), 0, rows_ - 1);
    return y * cols_ + x;
  }
  std::span<const Vec2> points_;
  Vec2 lo_;
  double cell_ = 1;
  int cols_ = 1, rows_ = 1;
  std::vector<int> start_, entries_;
};

// Homography (h22 = 1) from plane points to normalized image points by linear least squares
// (the plane points centred and scaled by the caller), with w > 0 at the points; false where the
// points do not determine one or some point would be behind the camera.
bool fit_homography(std::span<const Vec2> plane, std::span<const Vec2> image, Mat3* h) {
  if (!detail::least_squares_homography(plane, image, h)) return false;
  for (const Vec2& q : plane)
    if (!(h->row(2).dot(Vec3(q.x(), q.y(), 1.0)) > 0)) return false;
  return true;
}

struct Scored {
  std::vector<int> assignment;
  double residual = kInf;  // the rigid planar pose's image RMS, normalized units
};

struct Reading {
  std::vector<int> assignment;
  PoseResult pose;
  double prior_cost = 0;
};

}  // namespace

namespace detail {

std::vector<std::vector<int>> gate_lists(std::span<const Vec3> object,
                                         std::span<const Vec2> image,
                                         const MatchOptions& options) {
  std::vector<std::vector<int>> allowed(object.size());
  if (!options.prior) return allowed;
  for (size_t i = 0; i < object.size(); ++i) {
    const Vec3 q = *options.prior * object[i];
    if (!(q.z() > 0)) continue;
    const Vec2 predicted = q.head<2>() / q.z();
    for (size_t j = 0; j < image.size(); ++j)
      if ((image[j] - predicted).norm() <= options.gate) allowed[i].push_back(static_cast<int>(j));
  }
  return allowed;
}

double false_alarms(std::span<const Vec3> object, std::span<const Vec2> image, const Pose& pose,
                    const std::vector<int>& assignment, double noise, long bases) {
  const int n = static_cast<int>(object.size());
  Vec2 lo = image[0], hi = image[0];
  for (const Vec2& p : image) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double area = std::max((hi - lo).prod(), 1e-12);
  double rho = noise;
  for (int i = 0; i < n; ++i) {
    const Vec3 q = pose * object[i];
    if (!(q.z() > 0)) return kInf;
    rho = std::max(rho, (q.head<2>() / q.z() - image[assignment[i]]).norm());
  }
  const double per_point =
      std::min(1.0, M_PI * rho * rho * static_cast<double>(image.size()) / area);
  return std::max<double>(1, static_cast<double>(bases)) * std::pow(per_point, std::max(0, n - 4));
}

// Long (about 490 lines; not split yet): its steps (bases, predictions, scoring, confirmation,
// the symmetry probe, the chance count) are closures over one search state and one budget, in
// the order they run; splitting them means passing that state as a struct, as the general
// search's BasisSearch does.
MatchResult match_coplanar(std::span<const Vec3> object, std::span<const Vec2> image,
                           const MatchOptions& options, const GeometryInfo& info, bool probe) {
  const Clock::time_point t0 = Clock::now();
  MatchResult out;
  const int n = static_cast<int>(object.size()), m = static_cast<int>(image.size());
  auto elapsed_ms = [&] {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  };

  // The plane frame of the whole model, unit RMS: the coordinates the homographies map.
  Vec3 far = object[0];
  for (const Vec3& p : object)
    if ((p - info.centroid).squaredNorm() > (far - info.centroid).squaredNorm()) far = p;
  const Pose plane_from_object = plane_frame(info.centroid, far, info.normal);
  std::vector<Vec2> plane(n);
  double rms = 0;
  for (int i = 0; i < n; ++i) {
    plane[i] = (plane_from_object * object[i]).head<2>();
    rms += plane[i].squaredNorm() / n;
  }
  rms = std::sqrt(rms);
  for (Vec2& q : plane) q /= rms;

  // Gates from the prior, as the general search (sec. 17).
  const std::vector<std::vector<int>> allowed = gate_lists(object, image, options);

  // The model's basis. With a prior: the best-conditioned four points (gated lists are short).
  // Without: the best-conditioned of each point with three of its five nearest model neighbours
  // (image neighbours are then searched for them).
  std::array<int, 4> basis{0, 1, 2, 3};
  {
    double best = -1;
    auto consider_quad = [&](const std::array<int, 4>& b) {
      const double c = quad_condition({plane[b[0]], plane[b[1]], plane[b[2]], plane[b[3]]});
      if (c > best) {
        best = c;
        basis = b;
      }
    };
    if (options.prior) {
      for (int a = 0; a < n; ++a)
        for (int b = a + 1; b < n; ++b)
          for (int c = b + 1; c < n; ++c)
            for (int d = c + 1; d < n; ++d) consider_quad({a, b, c, d});
    } else {
      // A point and its three nearest neighbours where they are in general position (their
      // images are then among the image point's nearest); the next nearest where they are not.
      for (size_t keep = 3; keep <= 6 && !(best > kMinBasisCondition); ++keep) {
        for (int a = 0; a < n; ++a) {
          std::vector<int> near;
          for (int i = 0; i < n; ++i)
            if (i != a) near.push_back(i);
          const size_t k = std::min(keep, near.size());
          std::partial_sort(near.begin(), near.begin() + k, near.end(), [&](int x, int y) {
            return (plane[x] - plane[a]).squaredNorm() < (plane[y] - plane[a]).squaredNorm();
          });
          for (size_t x = 0; x < k; ++x)
            for (size_t y = x + 1; y < k; ++y)
              for (size_t z = y + 1; z < k; ++z) consider_quad({a, near[x], near[y], near[z]});
        }
      }
    }
    if (!(best > 1e-6)) {
      out.pose.status = Status::degenerate;
      out.pose.message = "coplanar model points without four in general position";
      return out;
    }
  }
  const BasisPlanar four({object[basis[0]], object[basis[1]], object[basis[2]], object[basis[3]]});
  // The other model points, nearest to the basis first: the first one's prediction is the
  // best a basis makes, and the cheapest test of it.
  std::vector<int> others;
  for (int i = 0; i < n; ++i)
    if (std::find(basis.begin(), basis.end(), i) == basis.end()) others.push_back(i);
  Vec2 basis_centre = Vec2::Zero();
  double basis_size = 0;
  for (int b : basis) basis_centre += plane[b] / 4;
  for (int a : basis)
    for (int b : basis) basis_size = std::max(basis_size, (plane[a] - plane[b]).norm());
  std::sort(others.begin(), others.end(), [&](int a, int b) {
    return (plane[a] - basis_centre).squaredNorm() < (plane[b] - basis_centre).squaredNorm();
  });
  // How far, in basis sizes, each of the first predictions reaches beyond the basis, and how
  // far from its image point it may land: with the noise known, kPredictionSigmas noise widths
  // amplified as a four-point homography amplifies them at that reach (growing with its
  // square); without, a share of the basis's image size.
  std::array<double, kCheckedPredictions> reach{};
  for (size_t k = 0; k < reach.size() && k < others.size(); ++k)
    reach[k] = std::max(1.0, 2 * (plane[others[k]] - basis_centre).norm() / basis_size);
  auto tolerance = [&](size_t k, double size) {
    if (options.noise > 0)
      return kPredictionSigmas * options.noise * (1 + reach[k]) * (1 + reach[k]);
    return kFirstPredictionShare * reach[k] * size;
  };

  const PointGrid grid(image);
  std::vector<char> used(m, 0);
  std::vector<int> assignment(n, -1);
  std::vector<Vec2> assigned(n);
  std::vector<Scored> best;  // the `confirm` lowest residuals
  Mat3 h;

  // Each non-basis model point to the nearest free image point to its image under `hom`
  // (allowed ones only, with a prior); false when one finds none, or the first lies further
  // than kFirstPredictionShare of `size` (normalized units).
  // The homography is fitted again to everything assigned so far at a few counts (5, 6, 8, 12,
  // ...): four noisy basis points extrapolate badly to the far side of a large target, and each
  // point assigned near the basis steadies the prediction of the next ones.
  std::vector<int> taken;
  std::vector<Vec2> fit_plane, fit_image;
  auto predict = [&](const Mat3& basis_hom, double size) {
    Mat3 hom = basis_hom;
    taken.clear();
    bool complete = true;
    int next_refit = 5;
    for (size_t k = 0; k < others.size() && complete; ++k) {
      const int i = others[k];
      const Vec3 x = hom * Vec3(plane[i].x(), plane[i].y(), 1.0);
      if (!(x.z() > 0)) {
        complete = false;
        break;
      }
      const Vec2 p = x.head<2>() / x.z();
      int j = -1;
      double d2 = kInf;
      if (options.prior) {
        for (int c : allowed[i])
          if (!used[c] && (image[c] - p).squaredNorm() < d2) {
            d2 = (image[c] - p).squaredNorm();
            j = c;
          }
      } else {
        const bool checked = k < kCheckedPredictions && size > 0;
        j = grid.nearest(p, used, &d2, checked ? std::pow(tolerance(k, size), 2) : kInf);
      }
      if (j < 0 || (k < kCheckedPredictions && size > 0 && d2 > std::pow(tolerance(k, size), 2))) {
        complete = false;
        break;
      }
      assignment[i] = j;
      used[j] = 1;
      taken.push_back(j);
      const int assigned_count = 5 + static_cast<int>(k);
      if (assigned_count == next_refit && k + 1 < others.size()) {
        next_refit = assigned_count < 6 ? 6 : assigned_count * 3 / 2;
        fit_plane.clear();
        fit_image.clear();
        for (int b : basis) {
          fit_plane.push_back(plane[b]);
          fit_image.push_back(image[assignment[b]]);
        }
        for (size_t q = 0; q <= k; ++q) {
          fit_plane.push_back(plane[others[q]]);
          fit_image.push_back(image[assignment[others[q]]]);
        }
        Mat3 refit;
        if (fit_homography(fit_plane, fit_image, &refit)) hom = refit;
      }
    }
    for (int j : taken) used[j] = 0;
    return complete;
  };
  // The full assignment's least-squares homography and its transfer residual; kept among the
  // best. Returns false where no homography fits it.
  // A homography fits any four points and leaves five with two degrees of freedom: it ranks
  // assignments poorly by itself (chance quintuples among a hundred spurious points fit one
  // better than the noisy truth does). The ranking is the rigid planar pose's residual (both
  // minima, planar.hpp, without OI), computed only where the homography's own residual, which
  // can only be lower, leaves the assignment a chance of being kept.
  auto rigid_residual = [&]() {
    const CheckedPoints points{object, assigned, info};
    const PoseResult p = planar_pose(points, PlanarOptions{});
    double r = kInf;
    auto consider = [&](const PoseResult& q) {
      if (!q.ok()) return;
      if (options.facing &&
          !((q.cam_from_object.rotation * *options.facing).dot(q.cam_from_object * info.centroid) < 0))
        return;
      r = std::min(r, q.residual_rms);
    };
    consider(p);
    for (const PoseResult& a : p.alternatives) consider(a);
    return r;
  };
  auto score = [&](Mat3* fitted) {
    for (int i = 0; i < n; ++i) assigned[i] = image[assignment[i]];
    ++out.assignments_scored;
    if (!fit_homography(plane, assigned, fitted)) return false;
    double sum = 0;
    for (int i = 0; i < n; ++i) {
      const Vec3 x = *fitted * Vec3(plane[i].x(), plane[i].y(), 1.0);
      sum += (x.head<2>() / x.z() - assigned[i]).squaredNorm();
    }
    const bool full = static_cast<int>(best.size()) >= options.confirm;
    if (full && std::sqrt(sum / n) >= best.back().residual) return true;
    for (const Scored& s : best)
      if (s.assignment == assignment) return true;
    const double residual = rigid_residual();
    if (!std::isfinite(residual)) return true;
    if (!full || residual < best.back().residual) {
      best.push_back({assignment, residual});
      std::sort(best.begin(), best.end(),
                [](const Scored& a, const Scored& b) { return a.residual < b.residual; });
      if (static_cast<int>(best.size()) > options.confirm) best.pop_back();
    }
    return true;
  };
  // The model's plane coordinates (unit RMS, about the centroid) in the basis's plane frame:
  // basis homographies predict the other points through it.
  Mat3 basis_from_model = Mat3::Identity();
  {
    const Pose to_basis = four.plane_from_object() * plane_from_object.inverse();
    const Vec3 o = to_basis * Vec3(0, 0, 0), ex = to_basis * Vec3(rms, 0, 0),
               ey = to_basis * Vec3(0, rms, 0);
    basis_from_model << ex.x() - o.x(), ey.x() - o.x(), o.x(), ex.y() - o.y(), ey.y() - o.y(),
        o.y(), 0, 0, 1;
  }
  // The image orientation of the first three basis points when the known side faces the
  // camera: reversed (normalized image coordinates run x right, y down, so a plane facing the
  // camera shows its own frame mirrored in y).
  double triangle_sign = 0;
  if (options.facing) {
    const Vec2 u = plane[basis[1]] - plane[basis[0]], v = plane[basis[2]] - plane[basis[0]];
    const double model_area = u.x() * v.y() - u.y() * v.x();
    const Vec3 model_normal = plane_from_object.rotation.row(2).transpose();
    triangle_sign = -model_area * (model_normal.dot(*options.facing) > 0 ? 1 : -1);
  }
  // The fourth basis point in the affine frame of the first three (model plane).
  Vec2 basis_affine;
  {
    Eigen::Matrix2d frame;
    frame.col(0) = plane[basis[1]] - plane[basis[0]];
    frame.col(1) = plane[basis[2]] - plane[basis[0]];
    basis_affine = frame.inverse() * (plane[basis[3]] - plane[basis[0]]);
  }
  // The side the model's plane frame shows the camera must be options.facing's.
  int facing_side = 0;
  if (options.facing) {
    const Vec3 basis_normal = four.plane_from_object().rotation.row(2).transpose();
    facing_side = basis_normal.dot(*options.facing) > 0 ? 1 : -1;
  }
  // One basis choice of image points: its homography predicts the other model points, which
  // take the nearest free image points; the assignment is scored, and the prediction made again
  // from the whole assignment's homography (four noisy points predict far points less well than
  // all of them do).
  auto try_basis = [&](int j0, int j1, int j2, int j3) {
    const std::array<Vec2, 4> quad{image[j0], image[j1], image[j2], image[j3]};
    Mat3 hb;
    if (!four.homography(quad, &hb)) return;
    if (facing_side != 0 && BasisPlanar::side(hb) != facing_side) return;
    double size = 0;
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) size = std::max(size, (quad[a] - quad[b]).norm());
    const Mat3 hom = hb * basis_from_model;
    used[j0] = used[j1] = used[j2] = used[j3] = 1;
    assignment[basis[0]] = j0;
    assignment[basis[1]] = j1;
    assignment[basis[2]] = j2;
    assignment[basis[3]] = j3;
    if (predict(hom, size) && score(&h)) {
      const std::vector<int> first = assignment;
      if (predict(h, 0) && assignment != first) score(&h);
    }
    used[j0] = used[j1] = used[j2] = used[j3] = 0;
  };

  bool stopped = false;
  // The search leaves the confirmation and the symmetry probe their shares of the budget; the
  // confirmation stops at its share too (after one reading at least), and the probe has what is
  // left, so that the whole stays within the budget but for one confirmation's time.
  const double reserve_ms = probe ? kProbeBudgetMs + kConfirmBudgetMs : kConfirmBudgetMs;
  const double search_budget_ms =
      std::max(0.6 * options.budget_ms, options.budget_ms - reserve_ms);
  const double confirm_until_ms =
      probe ? std::max(0.8 * options.budget_ms, options.budget_ms - kProbeBudgetMs)
            : options.budget_ms;
  auto out_of_budget = [&] {
    if (options.max_bases > 0 && out.bases_tried > options.max_bases) return true;
    return options.budget_ms > 0 && out.bases_tried % kClockEvery == 0 &&
           elapsed_ms() > search_budget_ms;
  };
  if (options.prior) {
    for (int j0 : allowed[basis[0]])
      for (int j1 : allowed[basis[1]])
        for (int j2 : allowed[basis[2]])
          for (int j3 : allowed[basis[3]]) {
            if (stopped) break;
            if (j0 == j1 || j0 == j2 || j0 == j3 || j1 == j2 || j1 == j3 || j2 == j3) continue;
            ++out.bases_tried;
            if (out_of_budget()) {
              stopped = true;
              break;
            }
            try_basis(j0, j1, j2, j3);
          }
  } else {
    // Each image point's neighbours, nearest first (sorted as far as a round needs them).
    std::vector<std::vector<int>> neighbours(m);
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < m; ++k)
        if (k != j) neighbours[j].push_back(k);
    int previous = 0;
    for (int round : kNeighbourRounds) {
      const int k_max = std::min(round, m - 1);
      if (k_max <= previous || stopped) break;
      for (int j = 0; j < m; ++j) {
        std::vector<int>& list = neighbours[j];
        std::partial_sort(list.begin() + previous, list.begin() + k_max, list.end(),
                          [&](int a, int b) {
                            return (image[a] - image[j]).squaredNorm() <
                                   (image[b] - image[j]).squaredNorm();
                          });
      }
      for (int j0 = 0; j0 < m && !stopped; ++j0) {
        const std::vector<int>& near = neighbours[j0];
        for (int a = 0; a < k_max && !stopped; ++a)
          for (int b = 0; b < k_max && !stopped; ++b) {
            if (b == a) continue;
            const Vec2 u = image[near[a]] - image[j0], v = image[near[b]] - image[j0];
            // Seen from the known side, the first three keep (or reverse, as the model frame
            // says) their model orientation.
            if (facing_side != 0 && (u.x() * v.y() - u.y() * v.x()) * triangle_sign < 0) continue;
            // The fourth basis point where the first three put it by an affine map (a view
            // from far enough), within the perspective's departure from it.
            const Vec2 expected = image[j0] + basis_affine.x() * u + basis_affine.y() * v;
            const double reach2 =
                std::pow(kAffineShare * std::max({u.norm(), v.norm(), (u - v).norm()}), 2);
            for (int c = 0; c < k_max; ++c) {
              if (c == a || c == b) continue;
              if (std::max({a, b, c}) < previous) continue;  // an earlier round's
              if ((image[near[c]] - expected).squaredNorm() > reach2) continue;
              ++out.bases_tried;
              if (out_of_budget()) {
                stopped = true;
                break;
              }
              try_basis(j0, near[a], near[b], near[c]);
            }
          }
      }
      previous = k_max;
      // A complete assignment whose residual is what the noise alone leaves (the chi-square
      // bound of its 2n - 8 degrees of freedom, three deviations up) ends the search after the
      // round that found it, once the neighbourhoods are wide enough that a target's basis is
      // rarely outside them (kEarlyExitNeighbours): in clutter, a few points can fit by chance
      // as well as the noise allows, and the true reading must have had its chance to beat
      // them.
      if (probe && options.noise > 0 && n > 4 && !best.empty() && k_max >= kEarlyExitNeighbours) {
        const double dof = 2.0 * n - 8;
        const double bound = (dof + 3 * std::sqrt(2 * dof)) * options.noise * options.noise;
        if (n * best.front().residual * best.front().residual <= bound) break;
      }
    }
  }
  out.exhausted = stopped;

  // Confirmation: the planar pose (both minima, refined by OI; Lu, Hager & Mjolsness 2000) of
  // each kept assignment; poses from behind are dropped when the side is known.
  std::vector<Reading> readings;
  auto confirm = [&](const std::vector<int>& assignment_to_confirm) {
    for (int i = 0; i < n; ++i) assigned[i] = image[assignment_to_confirm[i]];
    PlanarOptions planar;
    planar.refine_with_oi = true;
    planar.oi = options.oi;
    const PoseResult pose = planar_pose(object, assigned, planar);
    if (!pose.ok()) return;
    std::vector<PoseResult> minima{pose};
    for (const PoseResult& alt : pose.alternatives) minima.push_back(alt);
    for (PoseResult& p : minima) {
      p.alternatives.clear();
      if (!p.ok() || !all_in_front(p.cam_from_object, object)) continue;
      if (options.facing) {
        const Vec3 normal = p.cam_from_object.rotation * *options.facing;
        if (!(normal.dot(p.cam_from_object * info.centroid) < 0)) continue;
      }
      double prior_cost = 0;
      if (options.prior)
        for (int i = 0; i < n; ++i) {
          const Vec3 a = *options.prior * object[i], b = p.cam_from_object * object[i];
          prior_cost += (a.head<2>() / a.z() - b.head<2>() / b.z()).squaredNorm();
        }
      readings.push_back({assignment_to_confirm, p, prior_cost});
    }
  };
  for (const Scored& s : best) {
    if (options.budget_ms > 0 && !readings.empty() && elapsed_ms() > confirm_until_ms) break;
    confirm(s.assignment);
  }
  // Without the time to look for symmetric readings, the reading is not vouched for.
  bool unprobed = false;
  if (probe && !readings.empty() && options.budget_ms > 0 &&
      elapsed_ms() >= options.budget_ms - kMinProbeMs)
    unprobed = true;
  else if (probe && !readings.empty()) {
    // The model's own symmetries: the best reading's image points searched again, alone and
    // exhaustively. In clutter the search above can stop before it meets a symmetric reading
    // (its basis partners lie among other neighbours than the true ones), and a symmetric
    // target would then be guessed rather than reported.
    const Reading* top = &readings.front();
    for (const Reading& r : readings)
      if (r.pose.residual_rms < top->pose.residual_rms) top = &r;
    const std::vector<int> chosen_points = top->assignment;
    std::vector<Vec2> own(n);
    for (int i = 0; i < n; ++i) own[i] = image[chosen_points[i]];
    MatchOptions alone = options;
    alone.prior = nullptr;
    // Untimed when the caller is (budget_ms 0: bounded by max_bases and by the probe's size, the
    // target's own n points), so that an untimed search gives the same answer on any machine.
    alone.budget_ms = options.budget_ms > 0 ? options.budget_ms - elapsed_ms() : 0;
    const MatchResult again = match_coplanar(object, own, alone, info, false);
    auto back = [&](const std::vector<int>& a) {
      std::vector<int> mapped(n);
      for (int i = 0; i < n; ++i) mapped[i] = chosen_points[a[i]];
      return mapped;
    };
    if (again.pose.ok()) {
      confirm(back(again.assignment));
      for (const MatchRival& r : again.rivals) confirm(back(r.assignment));
    }
  }
  out.search_ms = elapsed_ms();
  if (readings.empty()) {
    out.pose.status = stopped ? Status::not_converged : Status::degenerate;
    out.pose.message = stopped ? "correspondence search ran out of its budget"
                               : "no assignment of the image points fits the coplanar model";
    return out;
  }
  std::sort(readings.begin(), readings.end(), [](const Reading& a, const Reading& b) {
    return a.pose.residual_rms < b.pose.residual_rms;
  });
  // Readings the image cannot tell from the best (MatchOptions::noise); the same reading
  // (assignment and rotation) found twice counts once.
  const Reading& fit = readings.front();
  auto indistinguishable = [&](const Reading& r) {
    if (options.noise > 0) {
      const double delta = n * (r.pose.residual_rms * r.pose.residual_rms -
                                fit.pose.residual_rms * fit.pose.residual_rms);
      return delta < std::pow(options.distinct_sigmas * options.noise, 2);
    }
    return r.pose.residual_rms <= kSimilarResidual * fit.pose.residual_rms;
  };
  std::vector<const Reading*> alike;
  for (const Reading& r : readings) {
    if (!indistinguishable(r)) continue;
    bool duplicate = false;
    for (const Reading* a : alike)
      duplicate |= a->assignment == r.assignment &&
                   rotation_error_rad(a->pose.cam_from_object.rotation,
                                      r.pose.cam_from_object.rotation) < kSameReadingRad;
    if (!duplicate) alike.push_back(&r);
  }
  // With a prior, the reading closest to it (sec. 17: the deformation "and the difference from
  // the previous pose"); without, the best fitting.
  const Reading* chosen = alike.front();
  if (options.prior)
    for (const Reading* r : alike)
      if (r->prior_cost < chosen->prior_cost) chosen = r;
  out.pose = chosen->pose;
  out.assignment = chosen->assignment;
  for (int i = 0; i < n; ++i) assigned[i] = image[chosen->assignment[i]];
  {
    Mat3 fitted;
    out.deformation = fit_homography(plane, assigned, &fitted)
                          ? (std::abs(fitted.col(0).dot(fitted.col(1))) +
                             std::abs(fitted.col(0).squaredNorm() - fitted.col(1).squaredNorm())) /
                                std::pow((fitted.col(0).norm() + fitted.col(1).norm()) / 2, 2)
                          : kNaN;
  }
  out.pose.deformation = out.deformation;
  // A declared symmetry's image of the chosen reading is the chosen reading (the pose is
  // defined up to the symmetry group: Hodan et al. 2016 sec. 2); its tolerance is what the
  // noise lets two fits of the same points differ by.
  const double same_tolerance =
      std::max(options.distinct_sigmas * options.noise, 2 * chosen->pose.residual_rms);
  for (const Reading* r : alike)
    if (r != chosen &&
        !symmetry_between(chosen->pose.cam_from_object, r->pose.cam_from_object,
                          options.symmetries, object, same_tolerance))
      out.rivals.push_back({r->assignment, r->pose.cam_from_object, r->pose.residual_rms});
  out.ambiguous = !out.rivals.empty() || unprobed;
  // Could the chosen reading be chance? Without a prior, the search tried bases_tried bases;
  // a basis of four unrelated image points predicts the other n - 4 model points somewhere,
  // and each finds an image point within the reading's worst point residual rho (at least the
  // noise) with probability about pi rho^2 times the points' density. The expected number of
  // such chance readings (the "number of false alarms" of a contrario detection: Desolneux,
  // Moisan & Morel 2000; Moisan & Stival 2004 for point matches) must be below one for the
  // reading to stand; otherwise the image does not decide, however well the reading fits.
  // The rigidity a basis imposes is left out of the count (it is weak for small quadrilaterals,
  // BasisPlanar), which errs towards calling a reading uncertain.
  if (!options.prior) {
    out.false_alarms = false_alarms(object, image, out.pose.cam_from_object, out.assignment,
                                    options.noise, out.bases_tried);
    if (!(out.false_alarms < 1)) out.ambiguous = true;
  }
  return out;
}

}  // namespace detail

}  // namespace artrack
