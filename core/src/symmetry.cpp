#include "artrack/core/symmetry.hpp"

#include <algorithm>
#include <array>
#include <limits>

namespace artrack {

std::vector<Pose> cube_symmetries(const Vec3& centre) {
  std::vector<Pose> out;
  // Signed permutation matrices: each row has one +-1; keep those of determinant +1.
  std::array<int, 3> perm{0, 1, 2};
  do {
    for (int signs = 0; signs < 8; ++signs) {
      Mat3 r = Mat3::Zero();
      for (int i = 0; i < 3; ++i) r(i, perm[i]) = (signs >> i) & 1 ? -1.0 : 1.0;
      if (r.determinant() < 0) continue;
      out.emplace_back(r, centre - r * centre);
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  std::stable_partition(out.begin(), out.end(),
                        [](const Pose& s) { return s.rotation.isIdentity(0); });
  return out;
}

bool maps_onto_itself(std::span<const Vec3> points, const Pose& s, double tolerance) {
  for (const Vec3& p : points) {
    const Vec3 q = s * p;
    double nearest = std::numeric_limits<double>::infinity();
    for (const Vec3& o : points) nearest = std::min(nearest, (q - o).norm());
    if (!(nearest <= tolerance)) return false;
  }
  return true;
}

const Pose* symmetry_between(const Pose& a, const Pose& b, std::span<const Pose> symmetries,
                             std::span<const Vec3> points, double tolerance) {
  if (points.empty()) return nullptr;
  for (const Pose& s : symmetries) {
    const Pose as = a * s;
    double sum = 0;
    bool in_front = true;
    for (const Vec3& p : points) {
      const Vec3 qa = as * p, qb = b * p;
      in_front &= qa.z() > 0 && qb.z() > 0;
      if (!in_front) break;
      sum += (qa.head<2>() / qa.z() - qb.head<2>() / qb.z()).norm();
    }
    if (in_front && sum / static_cast<double>(points.size()) < tolerance) return &s;
  }
  return nullptr;
}

}  // namespace artrack
