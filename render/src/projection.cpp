#include "artrack/render/projection.hpp"

#include <glm/matrix.hpp>

namespace artrack::render {

Mat4 projection_from_intrinsics(const Camera& camera, int width, int height, double near_plane,
                                double far_plane) {
  const double w = width, h = height, n = near_plane, f = far_plane;
  // Written by (row, column) as the formula reads; GLM indexes [column][row].
  Mat4 p(0.0);
  p[0][0] = 2 * camera.fx / w;
  p[2][0] = 1 - 2 * (camera.cx + 0.5) / w;
  p[1][1] = 2 * camera.fy / h;
  p[2][1] = 2 * (camera.cy + 0.5) / h - 1;
  p[2][2] = -(f + n) / (f - n);
  p[3][2] = -2 * f * n / (f - n);
  p[2][3] = -1;
  return p;
}

Mat4 view_from_pose(const Pose& cam_from_object) {
  // gl_from_cv = diag(1, -1, -1): rows 1 and 2 of [R | t] change sign.
  static constexpr double kFlip[3] = {1, -1, -1};
  Mat4 v(1.0);
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col)
      v[col][row] = kFlip[row] * cam_from_object.rotation(row, col);
    v[3][row] = kFlip[row] * cam_from_object.translation(row);
  }
  return v;
}

Mat3x3 normal_matrix(const Mat4& model_view) {
  return glm::transpose(glm::inverse(Mat3x3(model_view)));
}

}  // namespace artrack::render
