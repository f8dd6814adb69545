// core/pose_covariance.hpp: the predicted covariance is the spread of the poses our solver
// actually returns under that noise (Monte Carlo), for 3D points and for a tag's four corners.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>

#include "artrack/core/pose_covariance.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/synthetic.hpp"

namespace artrack {
namespace {

using synthetic::Rng;

// The solver's pose errors, in the covariance's coordinates, over `trials` noisy images.
struct Spread {
  Mat6 empirical = Mat6::Zero();
  double mean_mahalanobis2 = 0;
};
Spread monte_carlo(const Pose& truth, const std::vector<Vec3>& object, double sigma, int trials,
                   Rng& rng, const Mat6& predicted) {
  std::normal_distribution<double> noise(0, sigma);
  Spread s;
  const Eigen::LDLT<Mat6> inverse(predicted);
  for (int k = 0; k < trials; ++k) {
    std::vector<Vec2> image;
    for (const auto& x : object) {
      const Vec3 p = truth * x;
      image.emplace_back(p.x() / p.z() + noise(rng), p.y() / p.z() + noise(rng));
    }
    SolveOptions options;
    options.posit.warm_start = &truth;
    const PoseResult r = solve(Method::automatic, object, image, options);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = rodrigues_from_rotation(r.cam_from_object.rotation * truth.rotation.transpose());
    e.tail<3>() = r.cam_from_object.translation - truth.translation;
    s.empirical += e * e.transpose() / trials;
    s.mean_mahalanobis2 += e.dot(inverse.solve(e)) / trials;
  }
  return s;
}

// Each standard deviation within kSpreadRatio of the prediction, and the mean squared
// Mahalanobis distance of the errors near its expectation, 6 (kMahalanobisTolerance).
constexpr double kSpreadRatio = 0.2;
constexpr double kMahalanobisTolerance = 0.8;

TEST(PoseCovariance, PredictsTheSpreadOfSolvedPoses) {
  Rng rng(21);
  for (int problem = 0; problem < 4; ++problem) {
    const auto p = synthetic::object_scene(rng, 8, 5, 0);
    const double sigma = 0.5 / 760;  // half a pixel at f = 760
    const auto predicted = pose_covariance(p.cam_from_object, p.object, sigma);
    ASSERT_TRUE(predicted);
    const Spread s = monte_carlo(p.cam_from_object, p.object, sigma, 1500, rng, *predicted);
    for (int i = 0; i < 6; ++i)
      EXPECT_NEAR(std::sqrt(s.empirical(i, i) / (*predicted)(i, i)), 1.0, kSpreadRatio)
          << "problem " << problem << " axis " << i;
    EXPECT_NEAR(s.mean_mahalanobis2, 6.0, kMahalanobisTolerance) << "problem " << problem;
  }
}

TEST(PoseCovariance, ATagsFourCornersToo) {
  Rng rng(3);
  const auto corners = synthetic::tag_corners(0.05);
  for (const Vec3& eye : {Vec3(0.05, -0.1, 0.4), Vec3(-0.2, -0.25, 0.3)}) {
    const Pose truth = synthetic::look_at(eye, Vec3::Zero());
    const double sigma = 0.2 / 700;
    const auto predicted = pose_covariance(truth, corners, sigma);
    ASSERT_TRUE(predicted);
    const Spread s = monte_carlo(truth, corners, sigma, 1500, rng, *predicted);
    for (int i = 0; i < 6; ++i)
      EXPECT_NEAR(std::sqrt(s.empirical(i, i) / (*predicted)(i, i)), 1.0, kSpreadRatio)
          << "axis " << i;
    EXPECT_NEAR(s.mean_mahalanobis2, 6.0, kMahalanobisTolerance);
  }
}

TEST(PoseCovariance, RefusesWhatDoesNotDetermineAPose) {
  const Pose pose(Mat3::Identity(), Vec3(0, 0, 1));
  EXPECT_FALSE(pose_covariance(pose, {Vec3(0, 0, 0), Vec3(1, 0, 0)}, 1e-3));
  EXPECT_FALSE(pose_covariance(pose, {Vec3(0, 0, 0), Vec3(0.1, 0, 0), Vec3(0.2, 0, 0),
                                      Vec3(0.3, 0, 0)}, 1e-3))
      << "collinear";
  EXPECT_FALSE(pose_covariance(pose, synthetic::tag_corners(0.05), 0));
  EXPECT_TRUE(pose_covariance(pose, synthetic::tag_corners(0.05), 1e-3));
}

}  // namespace
}  // namespace artrack
