// The coplanar branch of match_points (planar_correspondence.cpp), called by it after the
// shared input checks.
#pragma once

#include <span>

#include "artrack/core/correspondence.hpp"

namespace artrack::detail {

// For each model point, the image points within options.gate of where options.prior projects
// it (DeMenthon & Davis 1995 sec. 17); empty lists without a prior.
std::vector<std::vector<int>> gate_lists(std::span<const Vec3> object,
                                         std::span<const Vec2> image_normalized,
                                         const MatchOptions& options);

// The a contrario count of chance readings as good as `pose` with `assignment` after `bases`
// four-point bases were tried (planar_correspondence.cpp, where it is explained); for either
// search without a prior.
double false_alarms(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                    const Pose& pose, const std::vector<int>& assignment, double noise,
                    long bases);

// probe: after the search, look for the model's symmetric readings among the chosen image
// points alone (the probe itself does not probe again, and does not stop early).
MatchResult match_coplanar(std::span<const Vec3> object, std::span<const Vec2> image_normalized,
                           const MatchOptions& options, const GeometryInfo& info,
                           bool probe = true);

}  // namespace artrack::detail
