// Declared rotational symmetries of a point model: rigid maps S (object frame to object frame)
// that carry the model's points onto themselves, so that the image cannot tell a pose P from
// P * S. A symmetric object's pose is defined only up to its symmetry group, as object pose
// benchmarks treat it (Hodan et al. 2016, "On Evaluation of 6D Object Pose Estimation", ECCV
// workshops, sec. 2: the pose is a class of poses equivalent under the object's symmetries).
#pragma once

#include <span>
#include <vector>

#include "artrack/core/pose.hpp"

namespace artrack {

// The 24 proper rotations of a cube whose faces are perpendicular to the object frame's axes,
// about its centre (identity first): x -> R (x - centre) + centre, R the signed permutation
// matrices of determinant +1.
std::vector<Pose> cube_symmetries(const Vec3& centre);

// True when S maps every point within `tolerance` (object units) of some point of the set.
bool maps_onto_itself(std::span<const Vec3> points, const Pose& s, double tolerance);

// The symmetry of `symmetries` for which `a * S` and `b` put the points at the same places in
// the image (mean distance of their normalized projections below `tolerance`), or null when
// none does: two readings that are one answer up to the model's symmetries.
const Pose* symmetry_between(const Pose& a, const Pose& b, std::span<const Pose> symmetries,
                             std::span<const Vec3> points, double tolerance);

}  // namespace artrack
