// What more than one of ObjectTracker's source files use (private to app/track/src). The
// tracker is one class in several files, one part each:
//   object_tracker.cpp         construction, the frame (track(): texture, following,
//                              relocalization, the whole-frame search, the state's update),
//                              the motion gate, faces seen and creases
//   object_tracker_follow.cpp  following from the last pose: the starts, the attempts at a
//                              range and the verdict (pose_evidence), the region searched
//   object_tracker_edges.cpp   the edge fit: the model edges observed as image lines, OI with
//                              plane constraints (and NLL) on them, their residuals and covariance
//   object_tracker_rivals.cpp  rival edges: the choice among an edge's parallel lines
//                              (disambiguate) and poses equal up to the model's symmetries
//   object_tracker_points.cpp  the point track: corners or spots matched from the prediction
//   object_tracker_search.cpp  the whole-frame search and its confirmation, and the bare point
//                              sets' correspondence search
//   object_tracker_texture.cpp texture points: their part of the verdict and their update
#pragma once

#include <cmath>
#include <opencv2/core.hpp>

#include "artrack/track/object_acquisition.hpp"

namespace artrack::track::tracker_parts {

// Observed edges needed for a pose from lines (as NLL: four).
inline constexpr int kMinEdges = 4;
// Search range of a crease (an edge between two faces seen), pixels.
inline constexpr double kCreaseRangePx = 3.5;
// Of rival readings, the best must explain this share more outline than any other
// (ObjectAcquirer::Evidence::explained) to be taken.
inline constexpr double kExplainedMargin = 0.15;
// The near plane edges are cut at and points must lie beyond (object_acquisition.hpp).
inline constexpr double kNearZ = kNearPlaneZ;
// A spot fit whose residual exceeds this many times TrackingOptions::point_noise_px is uncertain
// (a followed spot model, and one found by the search over its faces).
inline constexpr double kSpotResidualNoises = 3;

inline double point_line_distance(cv::Point2d p, cv::Point2d a, cv::Point2d b) {
  const cv::Point2d ab = b - a, ap = p - a;
  const double len = std::hypot(ab.x, ab.y);
  return len > 0 ? std::abs(ab.x * ap.y - ab.y * ap.x) / len : std::hypot(ap.x, ap.y);
}

}  // namespace artrack::track::tracker_parts
