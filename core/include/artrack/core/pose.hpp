// A rigid transform named by the frames it maps between.
//
// `Pose cam_from_object` maps a point expressed in the object frame into the camera frame:
//   point_in_cam = cam_from_object * point_in_object = R * point_in_object + t.
// Composition reads right to left: cam_from_box = cam_from_tag * tag_from_box.
#pragma once

#include "artrack/core/types.hpp"

namespace artrack {

struct Pose {
  Mat3 rotation = Mat3::Identity();
  Vec3 translation = Vec3::Zero();

  static Pose identity() { return {}; }
  Pose() = default;
  Pose(const Mat3& r, const Vec3& t) : rotation(r), translation(t) {}

  Vec3 operator*(const Vec3& point) const { return rotation * point + translation; }
  Pose operator*(const Pose& rhs) const {
    return {rotation * rhs.rotation, rotation * rhs.translation + translation};
  }
  Pose inverse() const {
    const Mat3 rt = rotation.transpose();
    return {rt, -rt * translation};
  }
  bool is_finite() const { return rotation.allFinite() && translation.allFinite(); }
};

// Nearest rotation (Frobenius norm) to a 3x3 matrix, det = +1 enforced (the reflection case).
Mat3 nearest_rotation(const Mat3& m);

// Rotation <-> Rodrigues vector (axis * angle, radians), as OpenCV's cv::Rodrigues writes it.
Vec3 rodrigues_from_rotation(const Mat3& rotation);
Mat3 rotation_from_rodrigues(const Vec3& rodrigues);

}  // namespace artrack
