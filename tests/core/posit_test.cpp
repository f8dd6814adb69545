// POSIT (DeMenthon & Davis 1995): Appendix A, convergence (sec. 16), stopping rules, warm start
// (sec. 7), deformation measure (sec. 12), and its limits.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "artrack/core/posit.hpp"
#include "artrack/core/synthetic.hpp"
#include "matchers.hpp"

namespace artrack {
namespace {

using testing::kExactRelativeTranslation;
using testing::kExactRotationRad;
using testing::PoseNear;

const std::vector<Vec3> kCube{{0, 0, 0},  {10, 0, 0},  {10, 10, 0},  {0, 10, 0},
                              {0, 0, 10}, {10, 0, 10}, {10, 10, 10}, {0, 10, 10}};

TEST(Posit, ReproducesAppendixACubeToThePrintedDigits) {
  // Appendix A: focal length 760, image coordinates relative to the image centre.
  const std::vector<Vec2> pixels{{0, 0},    {80, -93}, {245, -77}, {185, 32},
                                 {32, 135}, {99, 35},  {247, 62},  {195, 179}};
  std::vector<Vec2> image;
  for (const Vec2& p : pixels) image.push_back(p / 760.0);
  PositOptions options;
  options.stop = PositStop::quantized;  // "loop until difference between 2 SOP images < 1 px"
  options.quantization_scale = 760.0;
  options.raw_rotation = true;  // Appendix A prints rows i, j, i x j as POS builds them
  const PoseResult result = posit(kCube, image, options);
  ASSERT_EQ(result.status, Status::ok) << result.message;
  const double printed[3][3] = {
      {0.49010, 0.85057, 0.19063}, {-0.56948, 0.14671, 0.80880}, {0.65997, -0.50495, 0.55629}};
  constexpr double kHalfLastDigit = 0.5e-5;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(result.cam_from_object.rotation(r, c), printed[r][c], kHalfLastDigit)
          << "row " << r << " col " << c;
  EXPECT_NEAR(result.cam_from_object.translation.x(), 0.0, kHalfLastDigit);
  EXPECT_NEAR(result.cam_from_object.translation.y(), 0.0, kHalfLastDigit);
  EXPECT_NEAR(result.cam_from_object.translation.z(), 40.02637, kHalfLastDigit);

  // The default, orthonormalized output is a rotation close to the printed matrix.
  options.raw_rotation = false;
  const PoseResult ortho = posit(kCube, image, options);
  EXPECT_NEAR(ortho.cam_from_object.rotation.determinant(), 1.0, 1e-12);
  EXPECT_LT((ortho.cam_from_object.rotation.transpose() * ortho.cam_from_object.rotation -
             Mat3::Identity())
                .norm(),
            1e-12);
  EXPECT_LT((ortho.cam_from_object.rotation - result.cam_from_object.rotation).norm(), 1e-3);
}

// Sec. 14-16: a 10 cm cube at distance ratios 4 to 40, 40 random orientations, three noise
// levels; with the quantized rule POSIT "would converge in four or five iterations".
TEST(Posit, ConvergesInAHandfulOfIterationsAtDistanceRatio4AndAbove) {
  synthetic::Rng rng(11);
  std::vector<double> iterations;
  for (int ratio = 4; ratio <= 40; ratio += 4)
    for (int level = 0; level < 3; ++level)
      for (int trial = 0; trial < 40; ++trial) {
        const auto problem = synthetic::object_scene(rng, 8, ratio, level);
        PositOptions options;
        options.stop = PositStop::quantized;
        options.quantization_scale = 760.0;
        const PoseResult result = posit(problem.object, problem.image_normalized, options);
        ASSERT_EQ(result.status, Status::ok) << result.message;
        iterations.push_back(result.iterations);
      }
  constexpr double kMeanIterations = 5.0;  // "four or five"
  constexpr double kMaxIterations = 10.0;
  EXPECT_LE(testing::mean(iterations), kMeanIterations);
  EXPECT_LE(*std::max_element(iterations.begin(), iterations.end()), kMaxIterations);
}

TEST(Posit, QuantizedAndEpsilonStoppingRulesAgree) {
  // An epsilon threshold of one pixel over the focal length is the analytic counterpart of
  // "the quantized SOP image stopped moving": the poses must agree far below the noise.
  synthetic::Rng rng(12);
  constexpr double kAgreementRad = 0.005;  // 0.3 degrees; noise gives ~1-3 degrees here
  for (int ratio = 4; ratio <= 40; ratio += 6)
    for (int level = 0; level < 3; ++level)
      for (int trial = 0; trial < 20; ++trial) {
        const auto problem = synthetic::object_scene(rng, 8, ratio, level);
        PositOptions quantized;
        quantized.stop = PositStop::quantized;
        quantized.quantization_scale = 760.0;
        PositOptions epsilon;
        epsilon.stop = PositStop::epsilon;
        epsilon.epsilon_threshold = 1.0 / 760.0;
        const PoseResult a = posit(problem.object, problem.image_normalized, quantized);
        const PoseResult b = posit(problem.object, problem.image_normalized, epsilon);
        ASSERT_TRUE(a.ok() && b.ok());
        EXPECT_LT(rotation_error_rad(a.cam_from_object.rotation, b.cam_from_object.rotation),
                  kAgreementRad);
        EXPECT_LE(std::abs(a.iterations - b.iterations), 4);  // measured max 4
      }
}

TEST(Posit, IsExactOnNoiseFreeObjectScenes) {
  synthetic::Rng rng(13);
  for (int ratio = 4; ratio <= 40; ratio += 4)
    for (int trial = 0; trial < 20; ++trial) {
      auto problem = synthetic::object_scene(rng, 8, ratio, 0);
      // Replace the quantized image by the exact projection.
      for (size_t i = 0; i < problem.object.size(); ++i) {
        const Vec3 q = problem.cam_from_object * problem.object[i];
        problem.image_normalized[i] = q.head<2>() / q.z();
      }
      PositOptions options;
      options.epsilon_threshold = 1e-14;
      const PoseResult result = posit(problem.object, problem.image_normalized, options);
      ASSERT_EQ(result.status, Status::ok) << result.message;
      EXPECT_TRUE(PoseNear(problem.cam_from_object, result.cam_from_object, kExactRotationRad,
                           kExactRelativeTranslation));
      EXPECT_LT(result.deformation, 1e-9);  // sec. 12: G = 0 for the exact pose
    }
}

TEST(Posit, WarmStartFromThePreviousFrameSavesIterations) {
  // Sec. 7: starting from the previous frame's eps_i. The previous pose is a small motion away.
  synthetic::Rng rng(14);
  std::vector<double> cold, warm;
  for (int trial = 0; trial < 200; ++trial) {
    const auto problem = synthetic::object_scene(rng, 8, 5, 1);
    Pose previous = problem.cam_from_object;
    previous.rotation = rotation_from_rodrigues(Vec3(0.02, -0.01, 0.015)) * previous.rotation;
    previous.translation += Vec3(0.1, 0.1, 0.3);
    PositOptions options;
    options.epsilon_threshold = 1e-9;
    cold.push_back(posit(problem.object, problem.image_normalized, options).iterations);
    options.warm_start = &previous;
    const PoseResult w = posit(problem.object, problem.image_normalized, options);
    ASSERT_TRUE(w.ok());
    warm.push_back(w.iterations);
  }
  EXPECT_LT(testing::mean(warm), testing::mean(cold) - 1.0);
}

TEST(Posit, DeformationPrefersTheRightCorrespondence) {
  // Sec. 12: a wrong correspondence deforms the object; G is larger.
  synthetic::Rng rng(15);
  int right = 0;
  constexpr int kTrials = 500;
  for (int trial = 0; trial < kTrials; ++trial) {
    const auto problem = synthetic::object_scene(rng, 8, 8, 1);
    const PositModel model = PositModel::build(problem.object);
    auto swapped = problem.image_normalized;
    std::swap(swapped[2], swapped[5]);
    right += pos_deformation(model, problem.image_normalized) < pos_deformation(model, swapped);
  }
  constexpr double kMinShare = 0.97;  // measured 495 / 500
  EXPECT_GE(right, kMinShare * kTrials);
}

TEST(Posit, ReportsCoplanarPointsInsteadOfMisSolving) {
  const std::vector<Vec3> square{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.2, 0}};
  const std::vector<Vec2> image{{0, 0}, {0.1, 0}, {0.1, 0.1}, {0, 0.1}, {0.05, 0.02}};
  const PoseResult result = posit(square, image);
  EXPECT_EQ(result.status, Status::degenerate);
  EXPECT_NE(std::string(result.message).find("coplanar"), std::string::npos);
}

TEST(Posit, SaysSoWhenItLandsWrongOnWideDepthRanges) {
  // Ansar & Daniilidis 2003's Point Simulation: depths from 20 to 200. POSIT may diverge or
  // converge to a wrong fixed point; whenever it reports ok, the pose must be the true one
  // (noise-free).
  synthetic::Rng rng(16);
  int ok = 0, flagged = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const auto problem = synthetic::point_simulation(rng, 6, 0.0);
    const PoseResult result = posit(problem.object, problem.image_normalized);
    if (result.ok()) {
      ++ok;
      EXPECT_TRUE(PoseNear(problem.cam_from_object, result.cam_from_object, 1e-6, 1e-6));
    } else {
      ++flagged;
      EXPECT_EQ(result.status, Status::not_converged);
      EXPECT_STRNE(result.message, "");
    }
  }
  EXPECT_GT(ok, 800);      // it still works most of the time ...
  EXPECT_GT(flagged, 10);  // ... and this protocol does make it fail
}

TEST(Posit, RejectsBadInput) {
  EXPECT_EQ(posit(std::vector<Vec3>(3, Vec3::Zero()), std::vector<Vec2>(3, Vec2::Zero())).status,
            Status::too_few);
  std::vector<Vec2> image(8, Vec2(0.1, 0.1));
  image[3].x() = kNaN;
  EXPECT_EQ(posit(kCube, image).status, Status::invalid_input);
  EXPECT_EQ(posit(kCube, std::vector<Vec2>(7, Vec2::Zero())).status, Status::invalid_input);
  EXPECT_EQ(posit(std::vector<Vec3>(5, Vec3::Ones()), std::vector<Vec2>(5, Vec2::Zero())).status,
            Status::degenerate);
}

}  // namespace
}  // namespace artrack
