// Pose type, Rodrigues vectors, absolute orientation, camera model, metrics.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <Eigen/SVD>

#include "artrack/core/absolute_orientation.hpp"
#include "artrack/core/camera.hpp"
#include "artrack/core/metrics.hpp"
#include "artrack/core/pose_result.hpp"
#include "artrack/core/synthetic.hpp"
#include "matchers.hpp"

namespace artrack {
namespace {

using testing::kExactRelativeTranslation;
using testing::kExactRotationRad;
using testing::PoseNear;

constexpr double kTight = 1e-12;

TEST(Pose, ComposesRightToLeftAndInverts) {
  synthetic::Rng rng(1);
  for (int trial = 0; trial < 100; ++trial) {
    const Pose cam_from_tag(synthetic::random_rotation(rng), Vec3(1, -2, 5));
    const Pose tag_from_box(synthetic::random_rotation(rng), Vec3(0.1, 0.2, 0.3));
    const Vec3 point_in_box(0.5, -0.25, 2.0);
    const Pose cam_from_box = cam_from_tag * tag_from_box;
    EXPECT_LT((cam_from_box * point_in_box - cam_from_tag * (tag_from_box * point_in_box)).norm(),
              kTight);
    const Pose identity = cam_from_box * cam_from_box.inverse();
    EXPECT_LT((identity.rotation - Mat3::Identity()).norm(), kTight);
    EXPECT_LT(identity.translation.norm(), kTight);
  }
}

TEST(Rodrigues, RoundTripsIncludingNearZeroAndNearPi) {
  synthetic::Rng rng(2);
  std::vector<Vec3> cases = {Vec3::Zero(), Vec3(1e-12, 0, 0), Vec3(0, 0, std::numbers::pi - 1e-9),
                             Vec3(std::numbers::pi - 1e-6, 0, 0) / std::sqrt(1.0)};
  for (int i = 0; i < 200; ++i) cases.push_back(Vec3::Random() * 1.8);
  for (const Vec3& r : cases) {
    const Mat3 rot = rotation_from_rodrigues(r);
    EXPECT_NEAR(rot.determinant(), 1.0, kTight);
    EXPECT_LT(rotation_error_rad(rot, rotation_from_rodrigues(rodrigues_from_rotation(rot))), 1e-9);
  }
}

TEST(NearestRotation, FixesTheReflectionCase) {
  Mat3 reflection = Mat3::Identity();
  reflection(2, 2) = -1;
  const Mat3 r = nearest_rotation(reflection);
  EXPECT_NEAR(r.determinant(), 1.0, kTight);
  EXPECT_LT((r * r.transpose() - Mat3::Identity()).norm(), kTight);
}

// The closed-form rotation fit must give the maximizer of tr(R^T M) over SO(3), as the SVD
// solution does, for general, rank-2 (coplanar objects), reflected and isotropic matrices.
TEST(AbsoluteOrientation, ClosedFormRotationFitMatchesTheSvdSolution) {
  synthetic::Rng rng(6);
  auto svd_solution = [](const Mat3& m) {
    Eigen::JacobiSVD<Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Mat3 u = svd.matrixU();
    if (u.determinant() * svd.matrixV().determinant() < 0) u.col(2) = -u.col(2);
    return Mat3(u * svd.matrixV().transpose());
  };
  std::uniform_real_distribution<double> u(0.01, 3.0);
  for (int trial = 0; trial < 2000; ++trial) {
    const Mat3 a = synthetic::random_rotation(rng), b = synthetic::random_rotation(rng);
    Vec3 s(u(rng), u(rng), u(rng));
    if (trial % 4 == 1) s(2) = 0;                                         // rank 2: coplanar object
    if (trial % 4 == 2) s(2) = -s(2);                                     // reflection: det(M) < 0
    if (trial % 4 == 3) s = Vec3::Constant(s(0)) + Vec3(0, 1e-9, -1e-9);  // near isotropic
    const Mat3 m = a * s.asDiagonal() * b.transpose();
    const Mat3 r = rotation_from_cross_covariance(m);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    EXPECT_NEAR((r.transpose() * m).trace(), (svd_solution(m).transpose() * m).trace(), 1e-12)
        << "trial " << trial;
  }
}

TEST(AbsoluteOrientation, RecoversRandomTransformsExactly) {
  synthetic::Rng rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const Pose target_from_source(synthetic::random_rotation(rng), Vec3(u(rng), u(rng), u(rng)));
    std::vector<Vec3> source, target;
    for (int i = 0; i < 3 + trial % 6; ++i) {
      source.emplace_back(u(rng), u(rng), u(rng));
      target.push_back(target_from_source * source.back());
    }
    const auto result = absolute_orientation(source, target);
    ASSERT_EQ(result.status, Status::ok);
    EXPECT_TRUE(PoseNear(target_from_source, result.target_from_source, kExactRotationRad, 1e-8));
  }
}

TEST(AbsoluteOrientation, ReturnsAProperRotationForMirroredNoisyPlanarData) {
  // Nearly coplanar points with noise can make the SVD solution V U^T a reflection; the result
  // must still be a rotation (det = +1).
  synthetic::Rng rng(4);
  std::normal_distribution<double> noise(0, 0.05);
  std::vector<Vec3> source{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}, target;
  for (const Vec3& p : source) target.emplace_back(p.x(), p.y(), -p.z() + noise(rng));
  target[0].z() += 0.3;  // make the reflected fit attractive
  const auto result = absolute_orientation(source, target);
  ASSERT_EQ(result.status, Status::ok);
  EXPECT_NEAR(result.target_from_source.rotation.determinant(), 1.0, kTight);
}

TEST(AbsoluteOrientation, ReportsCollinearAndTooFew) {
  const std::vector<Vec3> line{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  EXPECT_EQ(absolute_orientation(line, line).status, Status::degenerate);
  const std::vector<Vec3> two{{0, 0, 0}, {1, 0, 0}};
  EXPECT_EQ(absolute_orientation(two, two).status, Status::too_few);
}

TEST(Camera, UndistortionInvertsDistortion) {
  Camera camera;
  camera.fx = 520.0;
  camera.fy = 515.0;
  camera.cx = 320.3;
  camera.cy = 241.7;
  camera.dist = {-0.28, 0.09, 0.001, -0.0005, -0.01};
  synthetic::Rng rng(5);
  std::uniform_real_distribution<double> u(-0.55, 0.55);
  for (int i = 0; i < 500; ++i) {
    const Vec2 normalized(u(rng), u(rng) * 0.8);
    const Vec2 pixel = camera.pixel_from_normalized(normalized);
    // 1e-9 normalized is about 5e-7 px: far below any detector's precision.
    EXPECT_LT((camera.normalized_from_pixel(pixel) - normalized).norm(), 1e-9);
  }
}

TEST(Camera, ValidatesFocalLength) {
  Camera camera;
  std::string why;
  camera.fx = 0;
  EXPECT_FALSE(camera.is_valid(&why));
  EXPECT_NE(why.find("fx"), std::string::npos);
  camera.fx = 500;
  camera.fy = -1;
  EXPECT_FALSE(camera.is_valid(&why));
  EXPECT_NE(why.find("fy"), std::string::npos);
}

TEST(Metrics, RotationErrorIsTheAngleAndFailsOnNaN) {
  const Mat3 r = rotation_from_rodrigues(Vec3(0, 0.3, 0));
  EXPECT_NEAR(rotation_error_rad(Mat3::Identity(), r), 0.3, kTight);
  EXPECT_NEAR(rotation_error_rad(Mat3::Identity(), rotation_from_rodrigues(Vec3(0, 0, 3.1))), 3.1,
              1e-9);
  EXPECT_FALSE(std::isfinite(rotation_error_rad(Mat3::Identity(), Mat3::Constant(kNaN))));
  EXPECT_NEAR(relative_translation_error(Vec3(0, 0, 10), Vec3(0, 1, 10)), 0.1, kTight);
}

TEST(ClassifyPoints, NamesTheGeometry) {
  EXPECT_EQ(classify_points(std::vector<Vec3>{{1, 1, 1}, {1, 1, 1}, {1, 1, 1}}).geometry,
            PointGeometry::coincident);
  EXPECT_EQ(classify_points(std::vector<Vec3>{{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {5, 5, 5}}).geometry,
            PointGeometry::collinear);
  EXPECT_EQ(classify_points(synthetic::tag_corners(0.1)).geometry, PointGeometry::coplanar);
  EXPECT_EQ(classify_points(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}).geometry,
            PointGeometry::general);
}

}  // namespace
}  // namespace artrack
