#include "artrack/render/projection.hpp"

namespace artrack::render {

Mat4 projection_from_intrinsics(const Camera& camera, int width, int height, double near_plane,
                                double far_plane) {
  const double w = width, h = height, n = near_plane, f = far_plane;
  Mat4 p = Mat4::Zero();
  p(0, 0) = 2 * camera.fx / w;
  p(0, 2) = 1 - 2 * (camera.cx + 0.5) / w;
  p(1, 1) = 2 * camera.fy / h;
  p(1, 2) = 2 * (camera.cy + 0.5) / h - 1;
  p(2, 2) = -(f + n) / (f - n);
  p(2, 3) = -2 * f * n / (f - n);
  p(3, 2) = -1;
  return p;
}

Mat4 view_from_pose(const Pose& cam_from_object) {
  Mat4 v = Mat4::Identity();
  v.topLeftCorner<3, 3>() = gl_from_cv() * cam_from_object.rotation;
  v.topRightCorner<3, 1>() = gl_from_cv() * cam_from_object.translation;
  return v;
}

}  // namespace artrack::render
