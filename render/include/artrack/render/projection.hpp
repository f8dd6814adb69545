// GL matrices from the pinhole camera (docs/DESIGN.md conventions), in GLM: the GL side of
// render/ uses GLM's column-major matrices (double precision, as GL's fixed-function matrix
// stack takes them); core's Eigen poses are converted once, in view_from_pose.
//
// GL's eye looks down -z with y up; OpenCV's camera looks down +z with y down. The view is
// gl_from_cv * cam_from_object with gl_from_cv = diag(1, -1, -1). The projection puts a camera
// point on pixel (fx x/z + cx, fy y/z + cy) of a top-down image whose pixel centres are at
// integer coordinates: GL's window coordinates put pixel centres at i + 0.5, hence the + 0.5
// terms that the commonly copied K-to-GL formula leaves out.
#pragma once

#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"

namespace artrack::render {

// GL's layout: m[column][row]; glm::value_ptr(m) is what glLoadMatrixd takes.
using Mat4 = glm::dmat4;
using Mat3x3 = glm::dmat3;

Mat4 projection_from_intrinsics(const Camera& camera, int width, int height, double near_plane,
                                double far_plane);
// The one boundary between core's Eigen poses and GL's matrices: the model-view of an object
// at cam_from_object (OpenCV camera frame) in GL's eye frame.
Mat4 view_from_pose(const Pose& cam_from_object);
// The matrix that carries normals to eye space (inverse transpose of the model-view's upper
// 3x3), for shading; for a rigid model-view it is that rotation itself.
Mat3x3 normal_matrix(const Mat4& model_view);

}  // namespace artrack::render
