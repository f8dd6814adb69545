// NPL (Ansar & Daniilidis 2003 sec. 2.1-2.2, 3.2): exactness, coplanar points, Point Simulation 1
// and 2.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "artrack/core/npl.hpp"
#include "artrack/core/synthetic.hpp"
#include "matchers.hpp"

namespace artrack {
namespace {

using testing::PoseNear;

// Ansar & Daniilidis 2003 reports rotation error as |q - q_r| of unit quaternions (sec. 4.1).
double quaternion_error(const Mat3& truth, const Mat3& estimate) {
  const Eigen::Quaterniond a(truth);
  Eigen::Quaterniond b(estimate);
  if (a.dot(b) < 0) b.coeffs() *= -1;
  return (a.coeffs() - b.coeffs()).norm();
}

// Noise-free NPL goes through a QR solve whose conditioning degrades with distance / size;
// 1e-7 leaves room for the worst cases measured (~1e-8 at 10x the object's size).
constexpr double kNplExactRad = 1e-7;
constexpr double kNplExactTranslation = 1e-7;

TEST(Npl, RecoversTheExactPoseFromNoiseFreePoints) {
  synthetic::Rng rng(31);
  for (int n = 4; n <= 11; ++n)
    for (int trial = 0; trial < 100; ++trial) {
      const auto problem = synthetic::point_simulation(rng, n, 0.0);
      const PoseResult result = npl(problem.object, problem.image_normalized);
      ASSERT_EQ(result.status, Status::ok) << result.message;
      EXPECT_TRUE(PoseNear(problem.cam_from_object, result.cam_from_object, kNplExactRad,
                           kNplExactTranslation))
          << "n = " << n;
    }
}

TEST(Npl, HandlesCoplanarPoints) {
  // Point Experiment 3: a grid of points; also a tag's four corners and random planar sets.
  synthetic::Rng rng(32);
  std::vector<Vec3> grid;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) grid.emplace_back(8.0 * i, 8.0 * j, 0.0);
  std::uniform_real_distribution<double> u(-5, 5);
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<Vec3> points = trial % 3 == 0   ? grid
                               : trial % 3 == 1 ? synthetic::tag_corners(10)
                                                : std::vector<Vec3>{};
    while (points.size() < 6) points.emplace_back(u(rng), u(rng), 0.0);
    const auto problem = synthetic::planar_scene(rng, points, 20.0 + trial % 80, 1.0, 0.0);
    const PoseResult result = npl(problem.object, problem.image_normalized);
    ASSERT_EQ(result.status, Status::ok) << result.message;
    EXPECT_TRUE(PoseNear(problem.cam_from_object, result.cam_from_object, kNplExactRad,
                         kNplExactTranslation));
  }
}

// Point Simulation 1: six points, sigma 0.5 to 4 px clipped at 3 sigma, 400 poses per level.
TEST(Npl, DegradesGracefullyWithNoisePointSimulation1) {
  std::vector<double> rotation, translation;
  for (double sigma = 0.5; sigma <= 4.0; sigma += 0.5) {
    synthetic::Rng rng(33);
    std::vector<double> er, et;
    int flagged = 0;
    for (int trial = 0; trial < 400; ++trial) {
      const auto problem = synthetic::point_simulation(rng, 6, sigma);
      const PoseResult result = npl(problem.object, problem.image_normalized);
      if (!result.ok()) {
        // A linear solution that explains nothing is reported, not returned as a pose.
        ASSERT_EQ(result.status, Status::not_converged) << result.message;
        ++flagged;
        continue;
      }
      er.push_back(
          quaternion_error(problem.cam_from_object.rotation, result.cam_from_object.rotation));
      et.push_back(relative_translation_error(problem.cam_from_object.translation,
                                              result.cam_from_object.translation));
    }
    EXPECT_LE(flagged, 4) << "sigma " << sigma;  // measured: at most 2 of 400
    rotation.push_back(testing::mean(er));
    translation.push_back(testing::mean(et));
  }
  // Graceful: the error grows with the noise, no faster than linearly (same seeds at every
  // level, so the error scales with sigma), and stays small (measured: 0.0047 quaternion
  // error and 1.9 % translation error at 4 px).
  for (size_t i = 1; i < rotation.size(); ++i) {
    EXPECT_GT(rotation[i], rotation[i - 1]);
    EXPECT_GT(translation[i], translation[i - 1]);
  }
  constexpr double kLinearSlack = 1.25;
  EXPECT_LT(rotation.back() / rotation.front(), 8.0 * kLinearSlack);
  EXPECT_LT(rotation.back(), 0.01);
  EXPECT_LT(translation.back(), 0.05);
}

// Point Simulation 2: five to eleven points at 1.5 px.
TEST(Npl, ImprovesWithMorePointsPointSimulation2) {
  std::vector<double> rotation;
  for (int n = 5; n <= 11; ++n) {
    synthetic::Rng rng(34);
    std::vector<double> er;
    for (int trial = 0; trial < 400; ++trial) {
      const auto problem = synthetic::point_simulation(rng, n, 1.5);
      const PoseResult result = npl(problem.object, problem.image_normalized);
      ASSERT_EQ(result.status, Status::ok) << result.message;
      er.push_back(
          quaternion_error(problem.cam_from_object.rotation, result.cam_from_object.rotation));
    }
    rotation.push_back(testing::mean(er));
  }
  EXPECT_LT(rotation.back(), 0.6 * rotation.front());  // measured 0.0012 vs 0.0028
  EXPECT_LT(rotation[3], rotation[0]);                 // 8 points beat 5
}

TEST(Npl, UsesASpreadSubsetForManyPointsAndSaysSo) {
  synthetic::Rng rng(35);
  const auto problem = synthetic::point_simulation(rng, 30, 0.0);
  NplOptions options;
  options.max_linear_points = 8;
  const PoseResult result = npl(problem.object, problem.image_normalized, options);
  ASSERT_EQ(result.status, Status::ok);
  EXPECT_EQ(result.points_used, 8);
  EXPECT_NE(std::string(result.message).find("subset"), std::string::npos);
  EXPECT_TRUE(PoseNear(problem.cam_from_object, result.cam_from_object, kNplExactRad,
                       kNplExactTranslation));
}

TEST(Npl, RejectsDegenerateInput) {
  const std::vector<Vec3> line{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  const std::vector<Vec2> image{{0, 0}, {0.1, 0}, {0.2, 0}, {0.3, 0}};
  EXPECT_EQ(npl(line, image).status, Status::degenerate);
  EXPECT_EQ(npl(std::vector<Vec3>(3, Vec3::Zero()), std::vector<Vec2>(3, Vec2::Zero())).status,
            Status::too_few);
}

}  // namespace
}  // namespace artrack
