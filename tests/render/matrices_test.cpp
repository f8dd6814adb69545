// The GL-side matrices alone (GLM, no GL context): the projection and the view built from
// core's pose put a camera point on the pixel the pinhole model gives, pixel centres at
// integer coordinates; the normal matrix of a rigid view is its rotation.
#include <gtest/gtest.h>

#include <glm/matrix.hpp>
#include <glm/vec4.hpp>
#include <random>

#include "artrack/render/projection.hpp"

namespace artrack::render {
namespace {

constexpr int kW = 640, kH = 480;
constexpr double kPixelTolerance = 1e-9;

TEST(GlMatrices, ProjectionTimesViewLandsOnThePinholePixel) {
  Camera camera;
  camera.fx = 610.0;
  camera.fy = 598.0;
  camera.cx = 300.3;
  camera.cy = 251.7;
  const Mat4 p = projection_from_intrinsics(camera, kW, kH, 0.01, 100);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const Pose cam_from_object(rotation_from_rodrigues(Vec3(u(rng), u(rng), u(rng))),
                               Vec3(0.2 * u(rng), 0.2 * u(rng), 2 + u(rng)));
    const Vec3 x(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
    const glm::dvec4 clip = p * view_from_pose(cam_from_object) * glm::dvec4(x.x(), x.y(), x.z(), 1);
    // GL window coordinates (origin bottom-left, centres at i + 0.5) to a top-down image with
    // centres at integers.
    const double u_px = (clip.x / clip.w + 1) / 2 * kW - 0.5;
    const double v_px = kH - (clip.y / clip.w + 1) / 2 * kH - 0.5;
    const Vec2 expected = camera.project(cam_from_object * x);
    EXPECT_NEAR(u_px, expected.x(), kPixelTolerance);
    EXPECT_NEAR(v_px, expected.y(), kPixelTolerance);
    EXPECT_GT(clip.z / clip.w, -1);  // inside the depth range
    EXPECT_LT(clip.z / clip.w, 1);
  }
}

TEST(GlMatrices, NormalMatrixOfARigidViewIsItsRotation) {
  const Pose cam_from_object(rotation_from_rodrigues(Vec3(0.3, -0.2, 0.9)), Vec3(0.1, 0.2, 1.5));
  const Mat4 v = view_from_pose(cam_from_object);
  const Mat3x3 n = normal_matrix(v);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) EXPECT_NEAR(n[c][r], v[c][r], 1e-12);
  EXPECT_NEAR(glm::determinant(n), 1.0, 1e-12);
}

}  // namespace
}  // namespace artrack::render
