#include "artrack/core/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace artrack {

double rotation_error_rad(const Mat3& truth, const Mat3& estimate) {
  // The angle of truth^T estimate, from its trace; acos is ill-conditioned near 0 and pi, so use
  // atan2 of the skew part's norm and the symmetric part's trace.
  const Mat3 d = truth.transpose() * estimate;
  const double c = (d.trace() - 1.0) / 2.0;
  const Vec3 s{d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1)};
  const double angle = std::atan2(s.norm() / 2.0, c);
  return std::isfinite(angle) ? angle : std::numeric_limits<double>::infinity();
}

double relative_translation_error(const Vec3& truth, const Vec3& estimate) {
  const double e = (estimate - truth).norm() / truth.norm();
  return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
}

double reprojection_rms_normalized(const Pose& cam_from_object, std::span<const Vec3> object,
                                   std::span<const Vec2> image_normalized) {
  if (object.empty() || object.size() != image_normalized.size()) return kNaN;
  double sum = 0;
  for (size_t i = 0; i < object.size(); ++i) {
    const Vec3 q = cam_from_object * object[i];
    if (!(q.z() > 0)) return std::numeric_limits<double>::infinity();
    sum += (q.head<2>() / q.z() - image_normalized[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(object.size()));
}

double reprojection_rms_px(const Camera& camera, const Pose& cam_from_object,
                           std::span<const Vec3> object, std::span<const Vec2> image_px) {
  if (object.empty() || object.size() != image_px.size()) return kNaN;
  double sum = 0;
  for (size_t i = 0; i < object.size(); ++i) {
    const Vec3 q = cam_from_object * object[i];
    if (!(q.z() > 0)) return std::numeric_limits<double>::infinity();
    sum += (camera.project(q) - image_px[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(object.size()));
}

bool all_in_front(const Pose& cam_from_object, std::span<const Vec3> object) {
  return std::all_of(object.begin(), object.end(),
                     [&](const Vec3& p) { return (cam_from_object * p).z() > 0; });
}

}  // namespace artrack
