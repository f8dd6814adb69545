// GL matrices from the pinhole camera (docs/DESIGN.md conventions).
//
// GL's eye looks down -z with y up; OpenCV's camera looks down +z with y down. The view is
// gl_from_cv * cam_from_object with gl_from_cv = diag(1, -1, -1). The projection puts a camera
// point on pixel (fx x/z + cx, fy y/z + cy) of a top-down image whose pixel centres are at
// integer coordinates: GL's window coordinates put pixel centres at i + 0.5, hence the + 0.5
// terms that the commonly copied K-to-GL formula leaves out.
#pragma once

#include <Eigen/Core>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"

namespace artrack::render {

using Mat4 = Eigen::Matrix4d;

inline const Mat3& gl_from_cv() {
  static const Mat3 flip = Eigen::Vector3d(1, -1, -1).asDiagonal();
  return flip;
}

// Row-major meaning; pass .data() of the column-major Eigen matrix to glLoadMatrixd.
Mat4 projection_from_intrinsics(const Camera& camera, int width, int height, double near_plane,
                                double far_plane);
Mat4 view_from_pose(const Pose& cam_from_object);

}  // namespace artrack::render
