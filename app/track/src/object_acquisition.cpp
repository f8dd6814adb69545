#include "artrack/track/object_acquisition.hpp"

#include <algorithm>
#include <cstdlib>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <map>
#include <set>
#include <utility>

#include "artrack/core/absolute_orientation.hpp"

#include "artrack/core/correspondence.hpp"
#include "artrack/core/metrics.hpp"
#include "artrack/core/option_checks.hpp"

namespace artrack::track {

namespace {

// Two corners are joined by an edge when this share of the samples between them (their middle
// 70 %: the ends are the corners themselves) lie on an image edge across the segment, within
// kLegReach pixels (a corner detector places an obtuse corner a pixel or two off).
constexpr double kLegSupport = 0.8;
constexpr int kLegReach = 2;
constexpr double kSameLegCos = 0.9986;  // 3 degrees
// A face turned towards the camera, for the junction's edges (88 degrees).
constexpr double kFacingCos = 0.035;
constexpr long kLegsPerDirection = 2;
constexpr double kLegEndShare = 0.15;
// Image legs at a junction closer than this in direction are one line, not two edges.
constexpr double kMinLegSine = 0.17;  // 10 degrees
// Support is looked for within this many pixels of a hypothesis's projected edges (its pose
// rests on four corners alone).
constexpr int kHypothesisReach = 2;
constexpr double kSampleSpacingPx = 5;
constexpr double kEdgeEndShare = 0.12;
constexpr int kMinSamples = 12;
// The overrun is sampled over this share of each silhouette edge's length past each end.
constexpr double kOverrunShare = 0.3;
// Two hypotheses are one when they differ by less than this.
// A junction whose scaled orthographic G exceeds this many times the limit is not iterated on.
constexpr double kGiveUpShare = 3;
constexpr double kSameRotationRad = 0.12;
constexpr double kSameTranslationShare = 0.05;

// The k sample positions in [0, 1] of a k-point grid in bit-reversed order: 0.5, 0.25, 0.75,
// ... (every position once, spread out from the first ones), for k up to kMaxLegSamples.
constexpr int kMaxLegSamples = 32;
const std::vector<double>& bit_reversed(int k) {
  static const std::array<std::vector<double>, kMaxLegSamples + 1> table = [] {
    std::array<std::vector<double>, kMaxLegSamples + 1> t;
    for (int n = 1; n <= kMaxLegSamples; ++n) {
      int bits = 0;
      while ((1 << bits) < n) ++bits;
      for (int code = 0; code < (1 << bits); ++code) {
        int r = 0;
        for (int b = 0; b < bits; ++b)
          if (code & (1 << b)) r |= 1 << (bits - 1 - b);
        if (r < n) t[n].push_back(n > 1 ? r / (n - 1.0) : 0.5);
      }
    }
    return t;
  }();
  return table[std::clamp(k, 1, kMaxLegSamples)];
}

// std::lround without the library call (it was most of the leg search's time: ten a sample).
inline int round_half_away(double v) {
  return v >= 0 ? static_cast<int>(v + 0.5) : -static_cast<int>(0.5 - v);
}

cv::Point2d perpendicular(cv::Point2d d) {
  const double len = std::hypot(d.x, d.y);
  return len > 0 ? cv::Point2d(-d.y / len, d.x / len) : cv::Point2d(0, 0);
}

}  // namespace

ObjectGeometry object_geometry(const detect::TargetModel& model, std::vector<Vec3> normals) {
  ObjectGeometry g;
  g.points = model.points;
  g.faces = model.faces;
  g.normals = std::move(normals);
  std::map<std::pair<int, int>, int> index;
  for (size_t f = 0; f < model.faces.size(); ++f)
    for (size_t k = 0; k < model.faces[f].size(); ++k) {
      const auto key = std::minmax(model.faces[f][k], model.faces[f][(k + 1) % model.faces[f].size()]);
      auto it = index.find(key);
      if (it == index.end()) {
        it = index.emplace(key, static_cast<int>(g.edges.size())).first;
        g.edges.push_back({key.first, key.second, {}});
      }
      g.edges[static_cast<size_t>(it->second)].faces.push_back(static_cast<int>(f));
    }
  for (const auto& line : model.lines) {
    const auto key = std::minmax(line[0], line[1]);
    if (index.emplace(key, static_cast<int>(g.edges.size())).second)
      g.edges.push_back({key.first, key.second, {}});
  }
  double size = 0;
  for (const Vec3& p : g.points) size = std::max(size, (p - g.points.front()).norm());
  for (size_t f = 0; f < g.faces.size() && g.convex; ++f) {
    if (g.faces[f].empty() || f >= g.normals.size()) continue;
    const Vec3& a = g.points[static_cast<size_t>(g.faces[f][0])];
    for (const Vec3& p : g.points)
      if (g.normals[f].dot(p - a) > 1e-6 * size) {
        g.convex = false;
        break;
      }
  }
  return g;
}

std::vector<double> face_cosines(const ObjectGeometry& geometry, const Pose& pose, double near_z) {
  std::vector<double> cosines(geometry.faces.size(), -1.0);
  for (size_t f = 0; f < geometry.faces.size(); ++f) {
    const Vec3 normal = pose.rotation * geometry.normals[f];
    for (int k : geometry.faces[f]) {
      const Vec3 a = pose * geometry.points[static_cast<size_t>(k)];
      if (a.z() > near_z) cosines[f] = std::max(cosines[f], -normal.dot(a.normalized()));
    }
  }
  return cosines;
}

std::vector<bool> narrow_slivers(const ObjectGeometry& geometry, const Pose& pose,
                                 const Camera& camera, const std::vector<double>& cosines,
                                 const std::vector<bool>& seen, double max_width_px) {
  std::vector<bool> narrow(geometry.faces.size(), false);
  for (size_t f = 0; f < geometry.faces.size(); ++f) {
    if (!(cosines[f] > 0) || seen[f]) continue;
    std::vector<Vec2> p;
    for (int k : geometry.faces[f]) {
      const Vec3 a = pose * geometry.points[static_cast<size_t>(k)];
      if (!(a.z() > kNearPlaneZ)) break;
      p.push_back(camera.project(a));
    }
    if (p.size() != geometry.faces[f].size()) continue;
    // Width of a thin polygon: twice its area over its perimeter (a w x L strip: wL/(w+L)).
    double area2 = 0, perimeter = 0;
    for (size_t k = 0; k < p.size(); ++k) {
      const Vec2& a = p[k];
      const Vec2& b = p[(k + 1) % p.size()];
      area2 += a.x() * b.y() - b.x() * a.y();
      perimeter += (b - a).norm();
    }
    narrow[f] = perimeter > 0 && std::abs(area2) / perimeter <= max_width_px;
  }
  return narrow;
}

EdgeRole edge_role(const std::vector<int>& edge_faces, const std::vector<double>& cosines,
                   const std::vector<bool>& seen, const std::vector<bool>& narrow) {
  if (edge_faces.empty()) return EdgeRole::outline;
  int front = 0, n_seen = 0, sliver = -1;
  for (int f : edge_faces) {
    const size_t i = static_cast<size_t>(f);
    front += cosines[i] > 0;
    n_seen += seen[i];
    if (cosines[i] > 0 && !seen[i]) sliver = f;
  }
  if (n_seen >= 2) return EdgeRole::crease;
  if (front == 1 && n_seen == 1) return EdgeRole::outline;
  if (front == 1 && edge_faces.size() >= 2 && narrow[static_cast<size_t>(sliver)])
    return EdgeRole::outline;  // a narrow sliver's far edge
  if (front == 2 && n_seen == 1) return EdgeRole::sliver;
  return EdgeRole::hidden;
}

GradientImage::GradientImage(const cv::Mat& gray) : GradientImage(gray, cv::Rect(0, 0, gray.cols, gray.rows)) {}

GradientImage::GradientImage(const cv::Mat& gray, cv::Rect region) : size_(gray.size()) {
  cv::Mat g;
  if (gray.channels() == 3)
    cv::cvtColor(gray, g, cv::COLOR_BGR2GRAY);
  else
    g = gray;
  region &= cv::Rect(0, 0, g.cols, g.rows);
  origin_ = region.tl();
  if (region.empty()) return;
  cv::Mat smooth;
  cv::GaussianBlur(g(region), smooth, cv::Size(0, 0), 1.0);
  // Sobel's 3x3 kernel gives 8 times the derivative on a ramp (exact in 16 bits on 8-bit
  // input); the two kept interleaved, so that a lookup is one cache line: the leg search reads
  // some 10^5 scattered pixels a frame, and with two float planes (2.4 MB at 640x480) it waited
  // on memory.
  cv::Mat gx, gy;
  cv::Sobel(smooth, gx, CV_16S, 1, 0, 3);
  cv::Sobel(smooth, gy, CV_16S, 0, 1, 3);
  cv::merge(std::vector<cv::Mat>{gx, gy}, g_);
}

bool GradientImage::supports(cv::Point2d p, cv::Point2d n, int reach, double min_step) const {
  for (int k = -reach; k <= reach; ++k) {
    const int x = round_half_away(p.x + k * n.x) - origin_.x;
    const int y = round_half_away(p.y + k * n.y) - origin_.y;
    if (x < 0 || y < 0 || x >= g_.cols || y >= g_.rows) continue;
    const cv::Vec2s& v = g_.at<cv::Vec2s>(y, x);
    const double gx = v[0] / 8.0, gy = v[1] / 8.0;  // grey levels per pixel
    const double across = std::abs(gx * n.x + gy * n.y);
    // Mostly across the edge: within about 40 degrees of its normal.
    if (across >= min_step && across * across >= 0.6 * (gx * gx + gy * gy)) return true;
  }
  return false;
}

int GradientImage::direction_bin(cv::Point2d n) {
  // Folded onto the upper half-plane, the angle in [0, 180) decreases with its cosine: the bin
  // is how many bin boundaries (22.5, 45, ... degrees) have a larger cosine than n's.
  if (n.y < 0 || (n.y == 0 && n.x < 0)) n = -n;
  static const std::array<double, kMaskBins - 1> boundary_cos = [] {
    std::array<double, kMaskBins - 1> c{};
    for (int b = 1; b < kMaskBins; ++b) c[static_cast<size_t>(b - 1)] = std::cos(b * M_PI / kMaskBins);
    return c;
  }();
  int bin = 0;
  for (double c : boundary_cos) bin += n.x < c;
  return bin;
}

GradientImage::DirectionMask GradientImage::direction_mask(double min_step) const {
  DirectionMask mask;
  mask.origin_ = origin_;
  if (g_.empty()) return mask;
  // A pixel can pass supports() for a normal n in bin b only when its gradient is at least
  // min_step and within 39.2 degrees (cos^2 0.6) of n's line, so within 39.2 + 11.25 (half a
  // bin) of the bin's centre line: cos^2 50.5 = 0.405, taken as cos^2 51 deg = 0.396 (margin).
  constexpr double kBinCos2 = 0.396;
  std::array<cv::Point2d, kMaskBins> centre;
  for (int b = 0; b < kMaskBins; ++b) {
    const double a = (b + 0.5) * M_PI / kMaskBins;
    centre[static_cast<size_t>(b)] = {std::cos(a), std::sin(a)};
  }
  const float min_sobel2 = static_cast<float>(64.0 * min_step * min_step);  // Sobel: 8 x the step
  const int w = g_.cols, h = g_.rows, r = kMaskReach;
  // Row by row, in float lanes the compiler vectorizes: each bin's test over the whole row.
  std::vector<float> gx(static_cast<size_t>(w)), gy(gx.size()), g2(gx.size());
  std::vector<int> bits(gx.size());  // int lanes, as wide as the floats (vectorizes)
  std::vector<uchar> own(gx.size()), wide(static_cast<size_t>(w) * static_cast<size_t>(h));
  for (int y = 0; y < h; ++y) {
    const short* row = g_.ptr<short>(y);
    for (int x = 0; x < w; ++x) {
      gx[static_cast<size_t>(x)] = row[2 * x];
      gy[static_cast<size_t>(x)] = row[2 * x + 1];
    }
    for (int x = 0; x < w; ++x) {
      const float a = gx[static_cast<size_t>(x)], b = gy[static_cast<size_t>(x)];
      g2[static_cast<size_t>(x)] = a * a + b * b;
      bits[static_cast<size_t>(x)] = 0;
    }
    for (int b = 0; b < kMaskBins; ++b) {
      const float cx = static_cast<float>(centre[static_cast<size_t>(b)].x);
      const float cy = static_cast<float>(centre[static_cast<size_t>(b)].y);
      const int bit = 1 << b;
      const float cos2 = static_cast<float>(kBinCos2);
      for (int x = 0; x < w; ++x) {
        const size_t i = static_cast<size_t>(x);
        const float along = gx[i] * cx + gy[i] * cy;
        bits[i] |= (along * along >= cos2 * g2[i]) ? bit : 0;
      }
    }
    for (int x = 0; x < w; ++x) {
      const size_t i = static_cast<size_t>(x);
      own[i] = static_cast<uchar>(g2[i] >= min_sobel2 ? bits[i] : 0);
    }
    // OR over the row's 5 neighbours.
    uchar* out = &wide[static_cast<size_t>(y) * static_cast<size_t>(w)];
    auto row_or = [&](int x) {
      uchar v = 0;
      for (int k = std::max(0, x - r); k <= std::min(w - 1, x + r); ++k) v |= own[static_cast<size_t>(k)];
      return v;
    };
    for (int x = 0; x < std::min(r, w); ++x) out[x] = row_or(x);
    const uchar* o = own.data();
    for (int x = r; x < w - r; ++x) out[x] = o[x - 2] | o[x - 1] | o[x] | o[x + 1] | o[x + 2];
    for (int x = std::max(r, w - r); x < w; ++x) out[x] = row_or(x);
  }
  // And over the column's: supports() looks at floor(p + k n + 0.5), k in [-reach, reach],
  // each within `reach` pixels of floor(p + 0.5) in x and in y (|k n| <= reach).
  mask.bits_.create(h, w, CV_8U);
  for (int y = 0; y < h; ++y) {
    uchar* out = mask.bits_.ptr<uchar>(y);
    std::fill(out, out + w, uchar{0});
    for (int k = std::max(0, y - r); k <= std::min(h - 1, y + r); ++k) {
      const uchar* in = &wide[static_cast<size_t>(k) * static_cast<size_t>(w)];
      for (int x = 0; x < w; ++x) out[x] |= in[x];
    }
  }
  return mask;
}

bool AcquisitionOptions::is_valid(std::string* why) const {
  using detail::option_fails;
  if (!(max_corners >= 4)) return option_fails(why, "max_corners", ">= 4", max_corners);
  if (!(max_bases >= 1)) return option_fails(why, "max_bases", ">= 1", static_cast<double>(max_bases));
  if (!(max_deformation > 0 && std::isfinite(max_deformation)))
    return option_fails(why, "max_deformation", "finite and > 0", max_deformation);
  if (!(min_support >= 0 && min_support <= 1))
    return option_fails(why, "min_support", "in [0, 1]", min_support);
  if (!(min_size_px >= 0 && std::isfinite(min_size_px)))
    return option_fails(why, "min_size_px", "finite and >= 0", min_size_px);
  if (!(min_leg_px >= 0 && std::isfinite(min_leg_px)))
    return option_fails(why, "min_leg_px", "finite and >= 0", min_leg_px);
  if (!(max_legs >= 1)) return option_fails(why, "max_legs", ">= 1", max_legs);
  if (!(min_step >= 0 && std::isfinite(min_step)))
    return option_fails(why, "min_step", "finite and >= 0", min_step);
  return true;
}

ObjectAcquirer::ObjectAcquirer(const ObjectGeometry& geometry, const Camera& camera,
                               double seen_cos, AcquisitionOptions options)
    : geometry_(geometry), camera_(camera), seen_cos_(seen_cos), options_(options) {
  // Options out of range: no junctions, so possible() is false and nothing is searched.
  if (!options_.is_valid()) return;
  // Junctions: a vertex and three of its edge neighbours spanning a volume (a twentieth of the
  // legs' box at least: a vertex of a box qualifies, three edges of one face do not).
  const int n = static_cast<int>(geometry.points.size());
  std::vector<std::vector<std::pair<int, int>>> neighbours(n);  // (point, edge)
  for (size_t e = 0; e < geometry.edges.size(); ++e) {
    const auto& edge = geometry.edges[e];
    neighbours[edge.a].push_back({edge.b, static_cast<int>(e)});
    neighbours[edge.b].push_back({edge.a, static_cast<int>(e)});
  }
  for (int v = 0; v < n; ++v) {
    const auto& nb = neighbours[v];
    for (size_t i = 0; i < nb.size(); ++i)
      for (size_t j = i + 1; j < nb.size(); ++j)
        for (size_t k = j + 1; k < nb.size(); ++k) {
          const Vec3 a = geometry.points[nb[i].first] - geometry.points[v];
          const Vec3 b = geometry.points[nb[j].first] - geometry.points[v];
          const Vec3 c = geometry.points[nb[k].first] - geometry.points[v];
          const double volume = std::abs(a.cross(b).dot(c));
          if (!(volume > 0.05 * a.norm() * b.norm() * c.norm())) continue;
          junctions_.push_back({v,
                                {nb[i].first, nb[j].first, nb[k].first},
                                {nb[i].second, nb[j].second, nb[k].second}});
        }
  }
  find_symmetries();
}

void ObjectAcquirer::find_symmetries() {
  symmetries_ = {Pose{}};
  const auto& pts = geometry_.points;
  if (junctions_.empty() || pts.size() > kMaxSymmetryPoints) return;
  double size = 0;
  for (const Vec3& p : pts) size = std::max(size, (p - pts[0]).norm());
  const double tol = 1e-6 * std::max(size, 1e-12);
  std::set<std::pair<int, int>> edges;
  for (const auto& e : geometry_.edges) edges.insert(std::minmax(e.a, e.b));
  const Junction& j0 = junctions_[0];
  const std::array<Vec3, 4> source{pts[j0.vertex], pts[j0.legs[0]], pts[j0.legs[1]], pts[j0.legs[2]]};
  std::array<int, 3> order{0, 1, 2};
  for (const Junction& j : junctions_) {
    order = {0, 1, 2};
    do {
      const std::array<Vec3, 4> target{pts[j.vertex], pts[j.legs[order[0]]], pts[j.legs[order[1]]],
                                       pts[j.legs[order[2]]]};
      const AbsoluteOrientationResult a = absolute_orientation(source, target);
      if (a.status != Status::ok) continue;
      const Pose& s = a.target_from_source;
      bool maps = true;
      std::vector<int> image(pts.size(), -1);
      for (size_t i = 0; i < pts.size() && maps; ++i) {
        const Vec3 q = s * pts[i];
        for (size_t k = 0; k < pts.size(); ++k)
          if ((pts[k] - q).norm() < tol) {
            image[i] = static_cast<int>(k);
            break;
          }
        maps = image[i] >= 0;
      }
      for (auto it = edges.begin(); it != edges.end() && maps; ++it)
        maps = edges.count(std::minmax(image[it->first], image[it->second])) > 0;
      if (!maps) continue;
      const bool known = std::any_of(symmetries_.begin(), symmetries_.end(), [&](const Pose& k) {
        return (k.rotation - s.rotation).norm() < 1e-6 && (k.translation - s.translation).norm() < tol;
      });
      if (!known) symmetries_.push_back(s);
    } while (std::next_permutation(order.begin(), order.end()));
  }
}

std::vector<EdgeRole> ObjectAcquirer::edge_roles(const Pose& pose, std::vector<bool>* seen) const {
  const std::vector<double> cosines = face_cosines(geometry_, pose, kNearPlaneZ);
  *seen = faces_seen(cosines, seen_cos_);
  const std::vector<bool> narrow =
      narrow_slivers(geometry_, pose, camera_, cosines, *seen, kNarrowSliverPx);
  std::vector<EdgeRole> roles;
  roles.reserve(geometry_.edges.size());
  for (const auto& edge : geometry_.edges) roles.push_back(edge_role(edge.faces, cosines, *seen, narrow));
  return roles;
}

std::vector<bool> ObjectAcquirer::faces_seen(const std::vector<double>& cosines,
                                             double min_cos) const {
  std::vector<bool> seen(cosines.size(), false);
  for (size_t f = 0; f < cosines.size(); ++f) seen[f] = cosines[f] > min_cos;
  return seen;
}

namespace {
// A model's faces hiding its own edges (a concave model: a house's tower hides part of its
// floor). Built for one pose from the faces seen, wholly in front of the near plane: their image
// polygons and planes. Empty, and free to ask, for a convex model (no face of one can be in
// front of another's edge).
class SelfOcclusion {
 public:
  SelfOcclusion(const ObjectGeometry& geometry, const std::vector<bool>& seen, const Camera& camera,
                const Pose& pose) {
    if (geometry.convex) return;
    for (size_t f = 0; f < geometry.faces.size(); ++f) {
      if (f >= seen.size() || !seen[f] || geometry.faces[f].size() < 3) continue;
      Face o{static_cast<int>(f), {}, pose.rotation * geometry.normals[f], 0};
      bool in_front = true;
      for (int i : geometry.faces[f]) {
        const Vec3 q = pose * geometry.points[static_cast<size_t>(i)];
        in_front = in_front && q.z() > kNearPlaneZ;
        const Vec2 x = camera.project(q);
        o.polygon.emplace_back(static_cast<float>(x.x()), static_cast<float>(x.y()));
      }
      if (!in_front) continue;
      o.d = o.n.dot(pose * geometry.points[static_cast<size_t>(geometry.faces[f][0])]);
      faces_.push_back(std::move(o));
    }
  }
  // Whether the camera-frame point x of an edge on `edge_faces`, seen at pixel p, lies behind
  // another face.
  bool hides(const std::vector<int>& edge_faces, const Vec3& x, cv::Point2f p) const {
    for (const Face& o : faces_) {
      if (std::find(edge_faces.begin(), edge_faces.end(), o.face) != edge_faces.end()) continue;
      const double along = o.n.dot(x);
      if (!(std::abs(along) > 1e-12)) continue;
      // The face's plane meets the line of sight to x at s * x: before x when s < 1.
      if (o.d / along < 1 - 1e-6 && cv::pointPolygonTest(o.polygon, p, false) > 0) return true;
    }
    return false;
  }

 private:
  struct Face {
    int face;
    std::vector<cv::Point2f> polygon;
    Vec3 n;
    double d;
  };
  std::vector<Face> faces_;
};
}  // namespace

Hypothesis ObjectAcquirer::support(const GradientImage& gradient, const Pose& pose) const {
  Hypothesis h;
  h.pose = pose;
  std::vector<bool> seen;
  const std::vector<EdgeRole> roles = edge_roles(pose, &seen);
  // Parts of edges behind the model's own faces are neither evidence nor its absence.
  const SelfOcclusion occlusion(geometry_, seen, camera_, pose);
  for (size_t e = 0; e < geometry_.edges.size(); ++e) {
    const auto& edge = geometry_.edges[e];
    if (roles[e] == EdgeRole::hidden) continue;
    const Vec3 qa = pose * geometry_.points[edge.a], qb = pose * geometry_.points[edge.b];
    if (!(qa.z() > 0 && qb.z() > 0)) continue;
    const Vec2 pa = camera_.project(qa), pb = camera_.project(qb);
    const double length = (pa - pb).norm();
    if (!(length >= 2 * kSampleSpacingPx)) continue;
    const int k = static_cast<int>(length * (1 - 2 * kEdgeEndShare) / kSampleSpacingPx) + 1;
    for (int s = 0; s < k; ++s) {
      // Sampled along the 3D edge and projected point by point: with lens distortion the edge's
      // image is curved.
      const double t = kEdgeEndShare + (1 - 2 * kEdgeEndShare) * (k > 1 ? s / (k - 1.0) : 0.5);
      const Vec3 x = qa + t * (qb - qa);
      const Vec2 p = camera_.project(x);
      const Vec2 q = camera_.project(qa + (t + 0.01) * (qb - qa));
      if (p.x() < 1 || p.y() < 1 || p.x() > gradient.width() - 2 ||
          p.y() > gradient.height() - 2) {
        ++h.outside;  // outside the image: neither evidence nor its absence
        continue;
      }
      if (occlusion.hides(edge.faces, x, cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()))))
        continue;
      ++h.samples;
      if (gradient.supports({p.x(), p.y()}, perpendicular({q.x() - p.x(), q.y() - p.y()}),
                            kHypothesisReach, options_.min_step))
        ++h.supported;
    }
  }
  return h;
}

namespace {
// Copies of the outline for evidence()'s chance rate: shifted in kChanceCopies directions by
// kChanceShiftShare of the outline's bounding-box diagonal (at least kMinChanceShiftPx): beside
// the object, on the clutter around it and on its own print.
constexpr int kChanceCopies = 8;
constexpr double kChanceShiftShare = 0.25;
constexpr double kMinChanceShiftPx = 8;
// How far from a predicted outline sample its image edge may be (pixels, along the normal), and
// the least step (grey levels per pixel) that counts as one. Chosen on the generated benchmark
// (evidence_study): a small step keeps the true pose's outline under motion blur and flat light
// at a small rise in wrong poses scored high; requiring one polarity per edge cost more true
// poses (photo backgrounds turn an edge's contrast over) than it removed wrong ones
// (docs/TRACKING.md, "Rules and their evidence").
constexpr int kEvidenceReach = 1;
constexpr double kEvidenceStep = 3;

struct OutlineSample {
  cv::Point2d p, n;
  int edge;  // which outline edge (samples of an edge are consecutive)
};
}  // namespace

// The outline's samples at a pose (in front of the camera; anywhere in the image plane), and
// their bounding box. Two kinds of outline edge are left out, as neither says where the object
// is:
//  - the parts hidden behind a face of the model itself nearer the camera (a concave model: a
//    house's tower hides part of its floor's silhouette);
//  - an open model's edge with a single face (ViSP's models leave faces out) where it is not on
//    the model's projected convex hull: the face that is missing may be there in the world, and
//    the edge then a crease; on the hull it is the solid's silhouette whatever the missing faces.
static std::vector<OutlineSample> outline_samples(const ObjectGeometry& geometry,
                                                  const std::vector<EdgeRole>& roles,
                                                  const std::vector<bool>& seen,
                                                  const Camera& camera, const Pose& pose,
                                                  cv::Rect2d* box) {
  constexpr double kOnHullPx = 2;
  std::vector<OutlineSample> out;
  const SelfOcclusion occlusion(geometry, seen, camera, pose);
  std::vector<cv::Point2f> projected;
  for (const Vec3& p : geometry.points) {
    const Vec3 q = pose * p;
    if (q.z() > kNearPlaneZ) {
      const Vec2 x = camera.project(q);
      if (std::isfinite(x.x()) && std::isfinite(x.y()))
        projected.emplace_back(static_cast<float>(x.x()), static_cast<float>(x.y()));
    }
  }
  std::vector<cv::Point2f> hull;
  if (projected.size() >= 3) cv::convexHull(projected, hull);
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (size_t e = 0; e < geometry.edges.size(); ++e) {
    if (roles[e] != EdgeRole::outline) continue;
    const auto& edge = geometry.edges[e];
    Vec3 qa = pose * geometry.points[edge.a], qb = pose * geometry.points[edge.b];
    // Cut at the near plane: the part behind it is not seen.
    if (qa.z() < kNearPlaneZ && qb.z() < kNearPlaneZ) continue;
    if (qa.z() < kNearPlaneZ) qa = qb + (qb.z() - kNearPlaneZ) / (qb.z() - qa.z()) * (qa - qb);
    if (qb.z() < kNearPlaneZ) qb = qa + (qa.z() - kNearPlaneZ) / (qa.z() - qb.z()) * (qb - qa);
    const Vec2 pa = camera.project(qa), pb = camera.project(qb);
    const double length = (pa - pb).norm();
    if (!(length >= 2 * kSampleSpacingPx) || !std::isfinite(length)) continue;
    const bool open = edge.faces.size() == 1;
    // Far outside the image an edge says nothing; its samples are capped so that a pose with
    // an edge across a huge span cannot cost unbounded time.
    const int k = std::min(2000, static_cast<int>(length * (1 - 2 * kEdgeEndShare) / kSampleSpacingPx) + 1);
    for (int s = 0; s < k; ++s) {
      const double t = kEdgeEndShare + (1 - 2 * kEdgeEndShare) * (k > 1 ? s / (k - 1.0) : 0.5);
      const Vec3 x = qa + t * (qb - qa);
      const Vec2 p = camera.project(x);
      const Vec2 q = camera.project(qa + (t + 0.01) * (qb - qa));
      const cv::Point2f pf(static_cast<float>(p.x()), static_cast<float>(p.y()));
      if (open && (hull.size() < 3 || std::abs(cv::pointPolygonTest(hull, pf, true)) > kOnHullPx))
        continue;
      if (occlusion.hides(edge.faces, x, pf)) continue;
      out.push_back({{p.x(), p.y()}, perpendicular({q.x() - p.x(), q.y() - p.y()}), static_cast<int>(e)});
      x0 = std::min(x0, p.x());
      y0 = std::min(y0, p.y());
      x1 = std::max(x1, p.x());
      y1 = std::max(y1, p.y());
    }
  }
  if (box) *box = out.empty() ? cv::Rect2d() : cv::Rect2d(x0, y0, x1 - x0, y1 - y0);
  return out;
}

static double chance_shift_px(const cv::Rect2d& box) {
  return std::max(kMinChanceShiftPx, kChanceShiftShare * std::hypot(box.width, box.height));
}

cv::Rect ObjectAcquirer::evidence_region(const Pose& pose, cv::Size frame) const {
  std::vector<bool> seen;
  cv::Rect2d box;
  const std::vector<EdgeRole> roles = edge_roles(pose, &seen);
  outline_samples(geometry_, roles, seen, camera_, pose, &box);
  const double d = chance_shift_px(box) + kHypothesisReach + 4;  // and the gradient's support
  const cv::Rect2d grown(box.x - d, box.y - d, box.width + 2 * d, box.height + 2 * d);
  const cv::Rect2d frame_box(0, 0, frame.width, frame.height);
  const cv::Rect2d cut = grown & frame_box;
  if (cut.empty()) return {};
  return cv::Rect(static_cast<int>(std::floor(cut.x)), static_cast<int>(std::floor(cut.y)),
                  static_cast<int>(std::ceil(cut.width)), static_cast<int>(std::ceil(cut.height))) &
         cv::Rect(0, 0, frame.width, frame.height);
}

ObjectAcquirer::Evidence ObjectAcquirer::evidence(const GradientImage& gradient,
                                                  const Pose& pose) const {
  Evidence ev;
  std::vector<bool> seen;
  cv::Rect2d box;
  const std::vector<EdgeRole> roles = edge_roles(pose, &seen);
  const std::vector<OutlineSample> samples = outline_samples(geometry_, roles, seen, camera_, pose, &box);
  if (samples.empty()) return ev;
  const double m = kBorderMarginPx;
  auto observable = [&](cv::Point2d p) {
    return p.x >= m && p.y >= m && p.x <= gradient.width() - 1 - m && p.y <= gradient.height() - 1 - m;
  };
  // The samples found, of those shifted by `shift`; `observed` counts those in view.
  auto count = [&](cv::Point2d shift, int* observed) {
    int found = 0;
    *observed = 0;
    for (const OutlineSample& s : samples) {
      const cv::Point2d p = s.p + shift;
      if (!observable(p)) continue;
      ++*observed;
      found += gradient.supports(p, s.n, kEvidenceReach, kEvidenceStep);
    }
    return found;
  };
  const int found = count({0, 0}, &ev.samples);
  ev.in_view = static_cast<double>(ev.samples) / static_cast<double>(samples.size());
  if (ev.samples == 0) return ev;
  ev.found = static_cast<double>(found) / ev.samples;
  const double d = chance_shift_px(box);
  int tried = 0, by_chance = 0;
  for (int c = 0; c < kChanceCopies; ++c) {
    const double a = 2 * M_PI * c / kChanceCopies;
    int observed = 0;
    by_chance += count({d * std::cos(a), d * std::sin(a)}, &observed);
    tried += observed;
  }
  ev.chance = tried > 0 ? static_cast<double>(by_chance) / tried : 0.0;
  ev.confidence = ev.chance < 1 ? std::clamp((ev.found - ev.chance) / (1 - ev.chance), 0.0, 1.0) : 0.0;
  ev.explained = std::max(0.0, ev.found - ev.chance) * ev.samples;
  return ev;
}

double ObjectAcquirer::overrun(const GradientImage& gradient, const Pose& pose) const {
  std::vector<bool> seen;
  const std::vector<EdgeRole> roles = edge_roles(pose, &seen);
  int samples = 0, supported = 0;
  for (size_t e = 0; e < geometry_.edges.size(); ++e) {
    const auto& edge = geometry_.edges[e];
    // The edges of faces seen that end where a face seen does: silhouette edges and a sliver's
    // near side (not the model's lines, nor a sliver's own edges: a face seen nearly edge-on has
    // edges too short and too foreshortened to say where its corners are).
    const EdgeRole role = roles[e];
    if (role == EdgeRole::crease || role == EdgeRole::hidden ||
        std::none_of(edge.faces.begin(), edge.faces.end(), [&](int f) { return seen[f]; }))
      continue;
    const Vec3 qa = pose * geometry_.points[edge.a], qb = pose * geometry_.points[edge.b];
    if (!(qa.z() > 0 && qb.z() > 0)) continue;
    const double length = (camera_.project(qa) - camera_.project(qb)).norm();
    if (!(length >= 2 * kSampleSpacingPx)) continue;
    const int k = std::max(2, static_cast<int>(kOverrunShare * length / kSampleSpacingPx));
    for (int end = 0; end < 2; ++end) {
      const Vec3& from = end == 0 ? qa : qb;
      const Vec3 along = end == 0 ? Vec3(qa - qb) : Vec3(qb - qa);  // outwards
      for (int s = 1; s <= k; ++s) {
        const Vec3 x = from + (kOverrunShare * s / k) * along;
        if (!(x.z() > 0)) continue;
        const Vec2 p = camera_.project(x), q = camera_.project(x + 0.01 * along);
        if (p.x() < 1 || p.y() < 1 || p.x() > gradient.width() - 2 ||
            p.y() > gradient.height() - 2)
          continue;
        ++samples;
        supported += gradient.supports({p.x(), p.y()}, perpendicular({q.x() - p.x(), q.y() - p.y()}),
                                       kHypothesisReach, options_.min_step);
      }
    }
  }
  return samples > 0 ? static_cast<double>(supported) / samples : 0.0;
}

// Long (about 160 lines): its three steps (the legs between corners, the bases tried at each
// junction, the hypotheses merged) share the legs, the budget's clock and the cursor that
// resumes the next frame's search where this one stopped; apart, each would take all three.
std::vector<Hypothesis> ObjectAcquirer::search(const GradientImage& gradient,
                                               const std::vector<cv::Point2d>& all_corners,
                                               long* cursor, AcquisitionStats* stats,
                                               const std::chrono::steady_clock::time_point* deadline) const {
  auto past_deadline = [&] { return deadline && std::chrono::steady_clock::now() >= *deadline; };
  AcquisitionStats local;
  AcquisitionStats& st = stats ? *stats : local;
  st = {};
  std::vector<Hypothesis> out;
  if (junctions_.empty()) return out;
  const int m = std::min<int>(static_cast<int>(all_corners.size()), options_.max_corners);
  st.corners = m;
  const std::vector<cv::Point2d> corners(all_corners.begin(), all_corners.begin() + m);
  // Legs: pairs of corners joined by an image edge.
  const double max_leg = 0.75 * std::hypot(gradient.width(), gradient.height());
  struct Leg {
    int to;
    double share, length;
    cv::Point2d direction;
  };
  std::vector<std::vector<Leg>> legs(m);
  static_assert(kLegReach <= GradientImage::kMaskReach);
  static_assert(GradientImage::kMaskReach == 2);  // the mask's unrolled box
  const GradientImage::DirectionMask mask = gradient.direction_mask(options_.min_step);
  for (int i = 0; i < m; ++i) {
    if ((i & 7) == 0 && past_deadline()) {
      // Out of time before a single basis: the next frame starts over (the legs are the
      // frame's own).
      st.exhausted = true;
      return out;
    }
    for (int j = i + 1; j < m; ++j) {
      const cv::Point2d d = corners[j] - corners[i];
      const double length = std::sqrt(d.x * d.x + d.y * d.y);  // std::hypot: a sixth of the scan
      if (length < options_.min_leg_px || length > max_leg) continue;
      const int k = std::clamp(static_cast<int>(length / kSampleSpacingPx), 6, kMaxLegSamples);
      const std::vector<double>& order = bit_reversed(k);
      const cv::Point2d n(-d.y / length, d.x / length);
      const int bin = GradientImage::direction_bin(n);
      // Samples in bit-reversed order (the middle, the quarters, ...), given up as soon as more
      // are missed than the share allows: most pairs of corners are not joined, and show it
      // within a few samples (m^2 / 2 pairs: 31000 for 250 corners).
      const int allowed_misses = static_cast<int>((1 - kLegSupport) * k);
      int supported = 0, missed = 0;
      for (int s = 0; s < k && missed <= allowed_misses; ++s) {
        const double t = kLegEndShare + (1 - 2 * kLegEndShare) * order[s];
        const cv::Point2d p = corners[i] + t * d;
        if (mask.may_support(p, bin) && gradient.supports(p, n, kLegReach, options_.min_step))
          ++supported;
        else
          ++missed;
      }
      if (missed > allowed_misses) continue;
      const double share = static_cast<double>(supported) / k;
      legs[i].push_back({j, share, length, d / length});
      legs[j].push_back({i, share, length, -d / length});
    }
  }
  // Per corner, the best supported legs (to a tenth), the longest of those first, and at most
  // two in one direction: a printed seam or a
  // texture corner half-way along an edge joins the corner to points on the same line, and a
  // cap that kept the strongest short legs would leave out the object's own far corner.
  for (auto& l : legs) {
    std::sort(l.begin(), l.end(), [](const Leg& a, const Leg& b) {
      const long qa = std::lround(10 * a.share), qb = std::lround(10 * b.share);
      return qa != qb ? qa > qb : a.length > b.length;
    });
    std::vector<Leg> kept;
    for (const Leg& leg : l) {
      if (static_cast<int>(kept.size()) >= options_.max_legs) break;
      const long same = std::count_if(kept.begin(), kept.end(), [&](const Leg& k) {
        return k.direction.dot(leg.direction) > kSameLegCos;
      });
      if (same < kLegsPerDirection) kept.push_back(leg);
    }
    l = std::move(kept);
  }
  std::vector<Vec2> normalized(m);
  for (int i = 0; i < m; ++i)
    normalized[i] = camera_.normalized_from_pixel(Vec2(corners[i].x, corners[i].y));
  std::vector<BasisPosit> bases;
  for (const Junction& j : junctions_)
    bases.emplace_back(std::array<Vec3, 4>{geometry_.points[j.vertex], geometry_.points[j.legs[0]],
                                           geometry_.points[j.legs[1]],
                                           geometry_.points[j.legs[2]]});
  auto distinct = [](cv::Point2d a, cv::Point2d b) {
    return std::abs(a.x * b.y - a.y * b.x) > kMinLegSine || a.dot(b) < 0;
  };
  const long start = m > 0 ? *cursor % m : 0;
  *cursor = 0;
  for (int step = 0; step < m && !st.exhausted; ++step) {
    const int c0 = static_cast<int>((start + step) % m);
    const auto& l = legs[c0];
    if (l.size() < 3) continue;
    ++st.junctions;
    for (size_t a = 0; a < l.size() && !st.exhausted; ++a)
      for (size_t b = 0; b < l.size() && !st.exhausted; ++b) {
        if (b == a || !distinct(l[a].direction, l[b].direction)) continue;
        for (size_t c = 0; c < l.size() && !st.exhausted; ++c) {
          if (c == a || c == b || !distinct(l[a].direction, l[c].direction) ||
              !distinct(l[b].direction, l[c].direction))
            continue;
          const std::array<Vec2, 4> image{normalized[c0], normalized[l[a].to],
                                          normalized[l[b].to], normalized[l[c].to]};
          for (size_t jn = 0; jn < junctions_.size(); ++jn) {
            if (++st.bases > options_.max_bases || ((st.bases & 31) == 0 && past_deadline())) {
              st.exhausted = true;
              *cursor = c0;  // the next frame starts at this corner
              break;
            }
            Pose pose;
            const double g = bases[jn].solve(image, &pose, kGiveUpShare * options_.max_deformation);
            if (!(g <= options_.max_deformation) || !pose.is_finite()) continue;
            ++st.deformed_little;
            if (!all_in_front(pose, geometry_.points)) continue;
            // The junction's edges must face the camera at its pose (a face beside each turned
            // towards it, however obliquely): they were seen.
            const std::vector<bool> seen = faces_seen(face_cosines(geometry_, pose, kNearPlaneZ), kFacingCos);
            bool legs_seen = true;
            for (int e : junctions_[jn].edges) {
              const auto& f = geometry_.edges[e].faces;
              legs_seen = legs_seen && (f.empty() || std::any_of(f.begin(), f.end(),
                                                                 [&](int x) { return seen[x]; }));
            }
            if (!legs_seen) continue;
            double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
            for (const Vec3& p : geometry_.points) {
              const Vec2 q = camera_.project(pose * p);
              x0 = std::min(x0, q.x());
              y0 = std::min(y0, q.y());
              x1 = std::max(x1, q.x());
              y1 = std::max(y1, q.y());
            }
            if (!(std::hypot(x1 - x0, y1 - y0) >= options_.min_size_px)) continue;
            Hypothesis h = support(gradient, pose);
            if (h.samples < kMinSamples || h.share() < options_.min_support) continue;
            out.push_back(h);
          }
        }
      }
  }
  std::sort(out.begin(), out.end(),
            [](const Hypothesis& a, const Hypothesis& b) { return a.supported > b.supported; });
  // Near-duplicates merged, also across the model's symmetries (P and P * S put the same model
  // in the same place: one explanation of the image, refined once).
  std::vector<Hypothesis> kept;
  for (const Hypothesis& h : out) {
    const bool same = std::any_of(kept.begin(), kept.end(), [&](const Hypothesis& k) {
      return std::any_of(symmetries_.begin(), symmetries_.end(), [&](const Pose& sym) {
        const Pose variant = h.pose * sym;
        return rotation_error_rad(k.pose.rotation, variant.rotation) < kSameRotationRad &&
               (k.pose.translation - variant.translation).norm() <
                   kSameTranslationShare * k.pose.translation.norm();
      });
    });
    if (!same) kept.push_back(h);
  }
  st.hypotheses = static_cast<int>(kept.size());
  return kept;
}

}  // namespace artrack::track
