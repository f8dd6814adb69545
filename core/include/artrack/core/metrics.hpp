// Pose error metrics used by tests and benchmarks (DeMenthon & Davis 1995 sec. 14.4 and Appendix B;
// Ansar & Daniilidis 2003 sec. 4.1).
#pragma once

#include <span>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"

namespace artrack {

// Angle in radians of the rotation taking `estimate` onto `truth` (Appendix B of DeMenthon & Davis
// 1995).
double rotation_error_rad(const Mat3& truth, const Mat3& estimate);
// |t_est - t_true| / |t_true| (DeMenthon & Davis 1995 sec. 14.4 "position error").
double relative_translation_error(const Vec3& truth, const Vec3& estimate);
// RMS distance between observed normalized points and the projections of the object points.
// Points at or behind the camera count as infinitely far (the result is +inf).
double reprojection_rms_normalized(const Pose& cam_from_object, std::span<const Vec3> object,
                                   std::span<const Vec2> image_normalized);
// The same in pixels of `camera` (distortion applied), against observed pixels.
double reprojection_rms_px(const Camera& camera, const Pose& cam_from_object,
                           std::span<const Vec3> object, std::span<const Vec2> image_px);
// True if every object point has z > 0 in the camera frame.
bool all_in_front(const Pose& cam_from_object, std::span<const Vec3> object);

}  // namespace artrack
