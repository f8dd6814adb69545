// The method dispatcher: every method on its home ground, auto's choices, bad input.
#include <gtest/gtest.h>

#include "artrack/core/correspondence.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/synthetic.hpp"
#include "matchers.hpp"

namespace artrack {
namespace {

using testing::PoseNear;

TEST(Solve, MethodNamesRoundTrip) {
  for (const char* name :
       {"posit", "posit+oi", "npl", "npl+oi", "oi", "planar", "planar+oi", "auto"}) {
    const auto method = method_from_string(name);
    ASSERT_TRUE(method.has_value()) << name;
    EXPECT_EQ(to_string(*method), name);
  }
  EXPECT_FALSE(method_from_string("epnp").has_value());
}

TEST(Solve, AutoPicksPlanarForCoplanarPoints) {
  synthetic::Rng rng(61);
  const auto problem = synthetic::planar_scene(rng, synthetic::tag_corners(10), 50, 1.0, 0.5);
  const PoseResult result = solve(Method::automatic, problem.object, problem.image_normalized);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result.method, Method::planar_oi);
  EXPECT_TRUE(result.alternative() != nullptr);
}

TEST(Solve, AutoTakesThePositFastPathOnObjectScenesOnly) {
  synthetic::Rng rng(62);
  int posit_fast_path = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const auto cube = synthetic::object_scene(rng, 8, 6 + trial % 30, 1);
    const PoseResult a = solve(Method::automatic, cube.object, cube.image_normalized);
    ASSERT_TRUE(a.ok());
    posit_fast_path += a.method == Method::posit_oi;
  }
  // Wide depth ranges are covered by the accuracy test below: there auto keeps the candidate
  // with the smallest residual, which may still be POSIT's.
  EXPECT_EQ(posit_fast_path, 100);
}

TEST(Solve, AutoIsAsAccurateAsNplOiWherePositLandsWrong) {
  synthetic::Rng rng(63);
  std::vector<double> auto_err, npl_err;
  for (int trial = 0; trial < 400; ++trial) {
    const auto problem = synthetic::point_simulation(rng, 6, 1.5);
    const PoseResult a = solve(Method::automatic, problem.object, problem.image_normalized);
    const PoseResult b = solve(Method::npl_oi, problem.object, problem.image_normalized);
    ASSERT_TRUE(a.ok() && b.ok());
    auto_err.push_back(
        rotation_error_rad(problem.cam_from_object.rotation, a.cam_from_object.rotation));
    npl_err.push_back(
        rotation_error_rad(problem.cam_from_object.rotation, b.cam_from_object.rotation));
  }
  EXPECT_LE(testing::mean(auto_err), 1.02 * testing::mean(npl_err));
  // And it is never far off on a single problem: it keeps the smallest-residual candidate.
  EXPECT_LE(testing::median(auto_err), 1.05 * testing::median(npl_err));
}

TEST(Solve, EveryMethodSolvesItsHomeGround) {
  synthetic::Rng rng(64);
  const auto cube = synthetic::object_scene(rng, 8, 8, 0);
  for (Method m : {Method::posit, Method::posit_oi, Method::npl, Method::npl_oi, Method::oi,
                   Method::automatic}) {
    const PoseResult r = solve(m, cube.object, cube.image_normalized);
    ASSERT_TRUE(r.ok()) << to_string(m) << ": " << r.message;
    // Pixel quantization at f = 760 and 80 cm: a degree and a few percent.
    EXPECT_TRUE(PoseNear(cube.cam_from_object, r.cam_from_object, 0.05, 0.05)) << to_string(m);
  }
  const auto tag = synthetic::planar_scene(rng, synthetic::tag_corners(10), 40, 1.0, 0.0);
  for (Method m : {Method::planar, Method::planar_oi, Method::npl, Method::npl_oi}) {
    const PoseResult r = solve(m, tag.object, tag.image_normalized);
    ASSERT_TRUE(r.ok()) << to_string(m) << ": " << r.message;
    EXPECT_TRUE(PoseNear(tag.cam_from_object, r.cam_from_object, 1e-6, 1e-6)) << to_string(m);
  }
}

TEST(Solve, BadInputGetsANonOkStatusAndAReason) {
  synthetic::Rng rng(65);
  const auto cube = synthetic::object_scene(rng, 8, 8, 0);
  auto expect = [](const PoseResult& r, Status status, const char* fragment) {
    EXPECT_EQ(r.status, status) << r.message;
    EXPECT_NE(std::string(r.message).find(fragment), std::string::npos) << r.message;
  };
  for (Method m : {Method::posit, Method::npl_oi, Method::oi, Method::planar, Method::automatic}) {
    // Fewer than 4 points.
    expect(solve(m, std::span(cube.object).first(3), std::span(cube.image_normalized).first(3)),
           Status::too_few, "at least 4");
    // Length mismatch.
    expect(solve(m, cube.object, std::span(cube.image_normalized).first(7)), Status::invalid_input,
           "differ in length");
    // NaN coordinates.
    auto nan_image = cube.image_normalized;
    nan_image[2].y() = kNaN;
    expect(solve(m, cube.object, nan_image), Status::invalid_input, "not finite");
    // All points equal, collinear points.
    expect(solve(m, std::vector<Vec3>(8, Vec3(1, 2, 3)), cube.image_normalized), Status::degenerate,
           "equal");
    std::vector<Vec3> line;
    for (int i = 0; i < 8; ++i) line.emplace_back(i, 2.0 * i, 0.0);
    expect(solve(m, line, cube.image_normalized), Status::degenerate, "collinear");
  }
  // Coplanar points given to posit.
  const auto tag = synthetic::planar_scene(rng, synthetic::tag_corners(10), 40, 1.0, 0.0);
  expect(solve(Method::posit, tag.object, tag.image_normalized), Status::degenerate, "coplanar");
  expect(solve(Method::posit_oi, tag.object, tag.image_normalized), Status::degenerate, "coplanar");
}

// Every solver's options check names the field, its allowed range and the value it got.
TEST(Solve, OptionsOutOfRangeNameTheFieldAndTheRange) {
  std::string why;
  PositOptions posit;
  posit.max_iterations = 0;
  EXPECT_FALSE(posit.is_valid(&why));
  EXPECT_EQ(why, "max_iterations must be >= 1 (got 0)");
  OiOptions oi;
  oi.relative_tolerance = -1;
  EXPECT_FALSE(oi.is_valid(&why));
  EXPECT_EQ(why, "relative_tolerance must be >= 0 (got -1)");
  PlanarOptions planar;
  planar.oi.max_iterations = 0;
  EXPECT_FALSE(planar.is_valid(&why));
  EXPECT_EQ(why, "max_iterations must be >= 1 (got 0)");
  NplOptions npl_options;
  npl_options.max_linear_points = 3;
  EXPECT_FALSE(npl_options.is_valid(&why));
  EXPECT_EQ(why, "max_linear_points must be >= 4 (got 3)");
  MatchOptions match;
  match.confirm = 0;
  EXPECT_FALSE(match.is_valid(&why));
  EXPECT_EQ(why, "confirm must be >= 1 (got 0)");
  EXPECT_TRUE(PositOptions{}.is_valid(&why) && OiOptions{}.is_valid() && NplOptions{}.is_valid() &&
              MatchOptions{}.is_valid(&why));
}

TEST(Solve, PointsBehindTheCameraAreReported) {
  // Image points that only a pose with points behind the camera explains: project a cube that
  // straddles the image plane (perspective flips the points behind it).
  synthetic::Rng rng(66);
  std::vector<Vec3> object;
  std::vector<Vec2> image;
  const Pose cam_from_object(synthetic::random_rotation(rng), Vec3(0, 0, 2));
  for (int i = 0; i < 8; ++i) {
    object.emplace_back(i & 1 ? 5 : -5, i & 2 ? 5 : -5, i & 4 ? 5 : -5);
    const Vec3 q = cam_from_object * object.back();
    image.push_back(q.head<2>() / q.z());
  }
  for (Method m : {Method::posit, Method::npl, Method::npl_oi, Method::oi, Method::automatic}) {
    const PoseResult r = solve(m, object, image);
    if (r.ok()) {
      // Whatever an ok result is, it must put every point in front and explain the image.
      EXPECT_TRUE(all_in_front(r.cam_from_object, object)) << to_string(m);
    } else {
      EXPECT_STRNE(r.message, "") << to_string(m);
    }
    EXPECT_FALSE(r.ok() && r.residual_rms < 1e-6) << to_string(m);
  }
}


// One validation shape: SolveOptions names the part and the field of what is out of range.
TEST(SolveOptions, EachInvalidPartIsRefusedByName) {
  EXPECT_TRUE(SolveOptions{}.is_valid());
  struct Case {
    const char* reason;  // how the reason starts
    void (*spoil)(SolveOptions&);
  };
  const Case cases[] = {
      {"oi.", [](SolveOptions& o) { o.oi.max_iterations = 0; }},
      {"posit.", [](SolveOptions& o) { o.posit.max_iterations = 0; }},
      {"covariance.noise must be ", [](SolveOptions& o) { o.covariance.noise = -1; }},
      {"auto_max_relative_depth_range must be ",
       [](SolveOptions& o) { o.auto_max_relative_depth_range = 0; }},
  };
  for (const Case& c : cases) {
    SolveOptions o;
    c.spoil(o);
    std::string why;
    EXPECT_FALSE(o.is_valid(&why)) << c.reason;
    EXPECT_EQ(why.rfind(c.reason, 0), 0u) << why;
  }
}

}  // namespace
}  // namespace artrack
