#include "artrack/track/spot_faces.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "artrack/core/oi.hpp"
#include "artrack/core/symmetry.hpp"

namespace artrack::track {

namespace {

// A symmetry maps a face's spots onto another face's within this share of the spots' smallest
// spacing (the scene refuses symmetries the points do not have at 1 %).
constexpr double kSymmetryTolerance = 0.02;
// Extending a reading: rounds of (predict the visible spots, take the nearest frame spot, OI).
constexpr int kExtendRounds = 3;
// A predicted spot takes a frame spot within this share of the smallest distance between
// predicted spots (a nearer neighbour is then never the wrong one), at most the tracker's gate.
constexpr double kGateShare = 0.45;

double smallest_spacing(const std::vector<Vec3>& points) {
  double s = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < points.size(); ++i)
    for (size_t j = i + 1; j < points.size(); ++j) s = std::min(s, (points[i] - points[j]).norm());
  return s;
}

}  // namespace

std::vector<Vec3> SpotFaces::outward_normals(const detect::TargetModel& model) {
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : model.points) centroid += p / static_cast<double>(model.points.size());
  std::vector<Vec3> normals;
  for (const auto& face : model.faces) {
    // Newell's normal of the polygon, turned away from the centroid.
    Vec3 n = Vec3::Zero(), c = Vec3::Zero();
    for (size_t k = 0; k < face.size(); ++k) {
      const Vec3& a = model.points[face[k]];
      const Vec3& b = model.points[face[(k + 1) % face.size()]];
      n += a.cross(b);
      c += a / static_cast<double>(face.size());
    }
    n.normalize();
    if (n.dot(c - centroid) < 0) n = -n;
    normals.push_back(n);
  }
  return normals;
}

SpotFaces::SpotFaces(const detect::TargetModel& model, std::vector<Vec3> normals,
                     std::vector<Pose> symmetries)
    : points_(model.points), faces_(model.faces), normals_(std::move(normals)),
      face_of_(model.points.size(), -1), symmetries_(std::move(symmetries)) {
  if (normals_.size() != faces_.size()) normals_ = outward_normals(model);
  for (size_t f = 0; f < faces_.size(); ++f) {
    Vec3 c = Vec3::Zero();
    for (int k : faces_[f]) {
      c += points_[k] / static_cast<double>(faces_[f].size());
      if (face_of_[k] < 0) face_of_[k] = static_cast<int>(f);
    }
    centres_.push_back(c);
  }
  const double tolerance = kSymmetryTolerance * smallest_spacing(points_);
  stabilizers_.resize(faces_.size());
  for (size_t f = 0; f < faces_.size(); ++f) {
    std::vector<Vec3> own;
    for (int k : faces_[f]) own.push_back(points_[k]);
    for (const Pose& s : symmetries_)
      if (maps_onto_itself(own, s, tolerance)) stabilizers_[f].push_back(s);
    if (faces_[f].size() < 4) continue;
    // One face of each orbit: skip a face some symmetry brings a searched face onto.
    bool covered = false;
    for (int g : searched_)
      for (const Pose& s : symmetries_)
        covered |= (s * centres_[g] - centres_[f]).norm() < tolerance &&
                   (s.rotation * normals_[g] - normals_[f]).norm() < 1e-6;
    if (!covered) searched_.push_back(static_cast<int>(f));
  }
}

std::vector<int> SpotFaces::visible(const Pose& pose, double min_cos) const {
  std::vector<bool> seen(faces_.size());
  for (size_t f = 0; f < faces_.size(); ++f) {
    const Vec3 c = pose * centres_[f];
    seen[f] = c.z() > 0 && -(pose.rotation * normals_[f]).dot(c.normalized()) > min_cos;
  }
  std::vector<int> out;
  for (size_t i = 0; i < points_.size(); ++i)
    if (face_of_[i] < 0 || seen[static_cast<size_t>(face_of_[i])]) out.push_back(static_cast<int>(i));
  return out;
}

// A pose predicts the spots it shows; each takes the nearest frame spot within the gate (pairs
// taken closest first, each spot once), and OI refits the pose on all of them (Lu, Hager &
// Mjolsness 2000), a few rounds. Spots that are not there (hidden, off the image, merged)
// are simply not taken.
SpotReading SpotFaces::follow(const Camera& camera, const std::vector<cv::Point2d>& spots_px,
                              Pose pose, double gate_px, double min_cos,
                              const OiOptions& oi) const {
  std::vector<Vec2> image;
  for (const auto& p : spots_px) image.push_back(camera.normalized_from_pixel(Vec2(p.x, p.y)));
  SpotReading r;
  for (int round = 0; round < kExtendRounds; ++round) {
    const std::vector<int> ids = visible(pose, min_cos);
    std::vector<Vec2> projected;
    bool in_front = true;
    for (int i : ids) {
      const Vec3 q = pose * points_[i];
      in_front &= q.z() > 0;
      projected.push_back(in_front ? camera.project(q) : Vec2::Zero());
    }
    if (!in_front || ids.size() < 4) return SpotReading{};
    double spacing = std::numeric_limits<double>::infinity();
    for (size_t a = 0; a < projected.size(); ++a)
      for (size_t b = a + 1; b < projected.size(); ++b)
        spacing = std::min(spacing, (projected[a] - projected[b]).norm());
    const double gate = std::min(gate_px, kGateShare * spacing);
    std::vector<std::tuple<double, int, int>> pairs;  // distance, visible index, spot
    for (size_t a = 0; a < ids.size(); ++a)
      for (size_t j = 0; j < spots_px.size(); ++j) {
        const double d = (projected[a] - Vec2(spots_px[j].x, spots_px[j].y)).norm();
        if (d < gate) pairs.emplace_back(d, static_cast<int>(a), static_cast<int>(j));
      }
    std::sort(pairs.begin(), pairs.end());
    std::vector<bool> model_taken(ids.size(), false), spot_taken(spots_px.size(), false);
    r.model_ids.clear();
    r.image_ids.clear();
    r.expected = static_cast<int>(ids.size());
    for (const auto& [d, a, j] : pairs) {
      if (model_taken[a] || spot_taken[j]) continue;
      model_taken[a] = spot_taken[j] = true;
      r.model_ids.push_back(ids[a]);
      r.image_ids.push_back(j);
    }
    if (r.model_ids.size() < 4) return SpotReading{};
    std::vector<Vec3> object;
    std::vector<Vec2> seen;
    for (size_t k = 0; k < r.model_ids.size(); ++k) {
      object.push_back(points_[r.model_ids[k]]);
      seen.push_back(image[r.image_ids[k]]);
    }
    const PoseResult refined = oi_refine(object, seen, pose, oi);
    if (!refined.ok()) return SpotReading{};
    pose = refined.cam_from_object;
  }
  double ss = 0;
  for (size_t k = 0; k < r.model_ids.size(); ++k)
    ss += (camera.project(pose * points_[r.model_ids[k]]) -
           Vec2(spots_px[r.image_ids[k]].x, spots_px[r.image_ids[k]].y))
              .squaredNorm();
  r.rms_px = std::sqrt(ss / static_cast<double>(r.model_ids.size()));
  r.cam_from_target = pose;
  r.ok = true;
  return r;
}

SpotReading SpotFaces::search(const Camera& camera, const std::vector<cv::Point2d>& spots_px,
                              const MatchOptions& base, double gate_px, double min_cos) const {
  SpotReading best;
  if (searched_.empty() || spots_px.size() < 4) return best;
  std::vector<Vec2> image;
  for (const auto& p : spots_px) image.push_back(camera.normalized_from_pixel(Vec2(p.x, p.y)));
  const double noise_px = base.noise * camera.fx;

  auto extend = [&](const Pose& pose) { return follow(camera, spots_px, pose, gate_px, min_cos, base.oi); };

  struct Candidate {
    SpotReading reading;
    size_t face_spots;   // the face it was found on
    bool face_undecided; // that face's search was ambiguous without a rival (chance, or unprobed)
  };
  std::vector<Candidate> candidates;
  bool exhausted = false;
  long bases = 0;
  for (int f : searched_) {
    std::vector<Vec3> own;
    for (int k : faces_[f]) own.push_back(points_[k]);
    MatchOptions options = base;
    options.prior = nullptr;
    options.facing = &normals_[f];
    options.symmetries = stabilizers_[f];
    options.budget_ms = base.budget_ms > 0 ? base.budget_ms / static_cast<double>(searched_.size()) : 0;
    const MatchResult m = match_points(own, image, options);
    exhausted |= m.exhausted;
    bases += m.bases_tried;
    if (!m.pose.ok()) continue;
    const bool undecided = m.ambiguous && m.rivals.empty();
    std::vector<Pose> readings{m.pose.cam_from_object};
    for (const MatchRival& rival : m.rivals) readings.push_back(rival.cam_from_object);
    for (const Pose& p : readings) {
      SpotReading r = extend(p);
      if (r.ok) candidates.push_back({std::move(r), own.size(), undecided});
    }
  }
  best.exhausted = exhausted;
  best.bases_tried = bases;
  if (candidates.empty()) return best;
  // The reading that explains the most spots, the better fit among those.
  auto better = [](const SpotReading& a, const SpotReading& b) {
    if (a.model_ids.size() != b.model_ids.size()) return a.model_ids.size() > b.model_ids.size();
    return a.rms_px < b.rms_px;
  };
  const Candidate* chosen = &candidates.front();
  for (const Candidate& c : candidates)
    if (better(c.reading, chosen->reading)) chosen = &c;
  best = chosen->reading;
  best.exhausted = exhausted;
  best.bases_tried = bases;
  // Rivals: readings that explain as many spots, as well within the noise (MatchOptions'
  // distinct_sigmas test), and that no declared symmetry relates to the chosen one.
  const double n = static_cast<double>(best.model_ids.size());
  const double tolerance =
      std::max(base.distinct_sigmas * base.noise, 2 * best.rms_px / camera.fx);
  const Pose identity;
  for (const Candidate& c : candidates) {
    if (&c == chosen || c.reading.model_ids.size() < best.model_ids.size()) continue;
    const double delta = n * (c.reading.rms_px * c.reading.rms_px - best.rms_px * best.rms_px);
    const double distinct = std::pow(base.distinct_sigmas * std::max(noise_px, 1e-3), 2);
    if (delta >= distinct) continue;
    if (symmetry_between(best.cam_from_target, c.reading.cam_from_target,
                         std::span<const Pose>(&identity, 1), points_, tolerance) ||
        symmetry_between(best.cam_from_target, c.reading.cam_from_target, symmetries_, points_,
                         tolerance))
      continue;
    ++best.rivals;
  }
  // A reading resting on one face whose search chance could explain (or had no time to probe
  // its symmetric readings), with no spot of another face to support it, is not decided.
  best.ambiguous = best.rivals > 0 || (chosen->face_undecided && best.model_ids.size() <= chosen->face_spots);
  return best;
}

}  // namespace artrack::track
