// End-to-end tests of `artrack solve`: the real executable on real files and stdin.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace artrack_test_pose {
struct Pose {
  double r[3][3];
  double t[3];
};
// A rotation of 0.7 rad about (1, 2, 3)/|.| and a translation in front of the camera.
inline Pose example() {
  const double n = std::sqrt(14.0), ax = 1 / n, ay = 2 / n, az = 3 / n, a = 0.7;
  const double c = std::cos(a), s = std::sin(a), C = 1 - c;
  return {{{c + ax * ax * C, ax * ay * C - az * s, ax * az * C + ay * s},
           {ay * ax * C + az * s, c + ay * ay * C, ay * az * C - ax * s},
           {az * ax * C - ay * s, az * ay * C + ax * s, c + az * az * C}},
          {1.0, -2.0, 60.0}};
}
}  // namespace artrack_test_pose

namespace {

struct RunResult {
  int exit_code = -1;
  std::string out;
};

// Runs the executable with `input` on stdin; stderr is merged into `out` only if asked.
RunResult run(const std::string& args, const std::string& input, bool merge_stderr = false) {
  // One input file per test: ctest runs the tests of this file in parallel.
  const std::string path = ::testing::TempDir() + "artrack_cli_" +
                           ::testing::UnitTest::GetInstance()->current_test_info()->name() +
                           ".json";
  {
    std::ofstream f(path, std::ios::binary);
    f << input;
  }
  const std::string cmd = std::string(ARTRACK_EXECUTABLE) + " " + args + " < " + path +
                          (merge_stderr ? " 2>&1" : " 2>/dev/null");
  RunResult result;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.out.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

const char* kCube =
    R"("object_points": [[0,0,0],[10,0,0],[10,10,0],[0,10,0],[0,0,10],[10,0,10],[10,10,10],[0,10,10]])";
const char* kCubeImage =
    R"("image_points": [[0,0],[80,-93],[245,-77],[185,32],[32,135],[99,35],[247,62],[195,179]])";

TEST(SolveCli, SolvesTheBundledAppendixAExample) {
  const RunResult r =
      run(std::string("solve --input ") + ARTRACK_DATA_DIR + "/examples/appendix_a_cube.json", "");
  ASSERT_EQ(r.exit_code, 0);
  const auto json = nlohmann::json::parse(r.out);
  const auto& result = json.at("results").at(0);
  EXPECT_EQ(result.at("status"), "ok");
  EXPECT_NEAR(result.at("t")[2].get<double>(), 40.02637, 1e-4);
  EXPECT_NEAR(result.at("R")[0][0].get<double>(), 0.4901, 1e-3);
  EXPECT_GT(result.at("solve_us").get<double>(), 0.0);
  EXPECT_TRUE(result.contains("deformation"));
  EXPECT_LT(result.at("reprojection_rms_px").get<double>(), 1.0);
}

TEST(SolveCli, OneBadProblemDoesNotTakeDownTheOthers) {
  const std::string input =
      std::string(R"({"camera": {"fx": 760, "fy": 760}, "method": "auto",
    "problems": [ {)") +
      kCube + "," + kCubeImage + R"(},
      {"object_points": [[0,0,0],[1,0,0],[0,1,0]], "image_points": [[0,0],[1,0],[0,1]]},
      {)" +
      kCube + R"(, "image_points": [[0,0],[80,-93]]},
      {)" +
      kCube +
      R"(, "image_points": [[0,0],[80,-93],[245,null],[185,32],[32,135],[99,35],[247,62],[195,179]]},
      {"object_points": [[1,1,1],[1,1,1],[1,1,1],[1,1,1]], "image_points": [[0,0],[1,0],[0,1],[1,1]]},
      {"object_points": [[0,0,0],[1,0,0],[2,0,0],[3,0,0]], "image_points": [[0,0],[1,0],[0,1],[1,1]]},
      {)" +
      kCube + "," + kCubeImage + R"(}]})";
  const RunResult r = run("solve", input);
  ASSERT_EQ(r.exit_code, 0);
  const auto results = nlohmann::json::parse(r.out).at("results");
  ASSERT_EQ(results.size(), 7u);
  EXPECT_EQ(results[0].at("status"), "ok");
  EXPECT_EQ(results[1].at("status"), "too_few");
  EXPECT_EQ(results[2].at("status"), "invalid_input");
  EXPECT_NE(results[2].at("error").get<std::string>().find("problems[2]"), std::string::npos);
  EXPECT_EQ(results[3].at("status"), "invalid_input");
  EXPECT_NE(results[3].at("error").get<std::string>().find("problems[3].image_points[2][1]"),
            std::string::npos);
  EXPECT_EQ(results[4].at("status"), "degenerate");
  EXPECT_EQ(results[5].at("status"), "degenerate");
  EXPECT_EQ(results[6].at("status"), "ok");
  for (const auto& result : results) {
    if (result.at("status") != "ok") {
      EXPECT_TRUE(result.contains("error"));
    }
  }
}

TEST(SolveCli, CoplanarPointsGivenToPositAreReported) {
  const std::string input = R"({"camera": {"fx": 800, "fy": 800, "cx": 320, "cy": 240},
    "method": "posit", "problems": [{"object_points": [[-5,-5,0],[5,-5,0],[5,5,0],[-5,5,0]],
    "image_points": [[250,170],[390,172],[388,310],[252,308]]}]})";
  const RunResult r = run("solve", input);
  ASSERT_EQ(r.exit_code, 0);
  const auto result = nlohmann::json::parse(r.out).at("results").at(0);
  EXPECT_EQ(result.at("status"), "degenerate");
  EXPECT_NE(result.at("error").get<std::string>().find("coplanar"), std::string::npos);
}

TEST(SolveCli, PlanarReturnsTheAlternativeMinimum) {
  const std::string input = R"({"camera": {"fx": 800, "fy": 800, "cx": 320, "cy": 240},
    "method": "planar", "problems": [{"object_points": [[-5,-5,0],[5,-5,0],[5,5,0],[-5,5,0]],
    "image_points": [[250,170],[390,172],[388,310],[252,308]]}]})";
  const RunResult r = run("solve", input);
  ASSERT_EQ(r.exit_code, 0);
  const auto result = nlohmann::json::parse(r.out).at("results").at(0);
  EXPECT_EQ(result.at("status"), "ok");
  ASSERT_TRUE(result.contains("alternative"));
  EXPECT_GE(result.at("alternative").at("reprojection_rms_px").get<double>(),
            result.at("reprojection_rms_px").get<double>());
}

TEST(SolveCli, UnreadableInputExitsTwoAndNamesTheField) {
  struct Case {
    std::string input, fragment;
  };
  const std::vector<Case> cases = {
      {"{not json", "not valid JSON"},
      {R"({"camera": {"fx": 760, "fy": 760}, "problems": [{"object_points": [[NaN,0,0]]}]})",
       "not valid JSON"},
      {R"({"problems": []})", "camera: is missing"},
      {R"({"camera": {"fx": 0, "fy": 760}, "problems": []})", "camera.fx: must be > 0"},
      {R"({"camera": {"fx": 760, "fy": -3}, "problems": []})", "camera.fy: must be > 0"},
      {R"({"camera": {"fx": 760, "fy": 760}, "method": "epnp", "problems": []})", "method:"},
      {R"({"camera": {"fx": 760, "fy": 760}, "options": {"max_iter": 3}, "problems": []})",
       "options.max_iter"},
      {R"({"camera": {"fx": 760, "fy": 760}})", "problems: is missing"},
  };
  for (const Case& c : cases) {
    const RunResult r = run("solve", c.input, true);
    EXPECT_EQ(r.exit_code, 2) << c.input;
    EXPECT_NE(r.out.find(c.fragment), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("-: "), std::string::npos) << "names the source: " << r.out;
  }
  const RunResult missing = run("solve --input /nonexistent/problems.json", "", true);
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.out.find("/nonexistent/problems.json"), std::string::npos);
}

TEST(SolveCli, AppliesLensDistortionToImagePoints) {
  // Points distorted with k1 = -0.2 must give the same pose as the undistorted ones.
  const std::string undistorted = R"({"camera": {"fx": 760, "fy": 760}, "method": "posit+oi",
    "problems": [{)" + std::string(kCube) +
                                  "," + kCubeImage + "}]}";
  const RunResult a = run("solve", undistorted);
  ASSERT_EQ(a.exit_code, 0);
  const auto ra = nlohmann::json::parse(a.out).at("results").at(0);
  // Distort the same pixels: x_d = x (1 + k1 r^2) in normalized coordinates.
  const double k1 = -0.2;
  const std::vector<std::array<double, 2>> px = {{0, 0},    {80, -93}, {245, -77}, {185, 32},
                                                 {32, 135}, {99, 35},  {247, 62},  {195, 179}};
  std::string pts = "[";
  for (size_t i = 0; i < px.size(); ++i) {
    const double x = px[i][0] / 760, y = px[i][1] / 760, r2 = x * x + y * y;
    if (i > 0) pts += ",";
    pts += "[" + std::to_string(760 * x * (1 + k1 * r2)) + "," +
           std::to_string(760 * y * (1 + k1 * r2)) + "]";
  }
  pts += "]";
  const std::string distorted = R"({"camera": {"fx": 760, "fy": 760, "dist": [-0.2, 0, 0, 0, 0]},
    "method": "posit+oi", "problems": [{)" +
                                std::string(kCube) + R"(, "image_points": )" + pts + "}]}";
  const RunResult b = run("solve", distorted);
  ASSERT_EQ(b.exit_code, 0);
  const auto rb = nlohmann::json::parse(b.out).at("results").at(0);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(ra.at("t")[i].get<double>(), rb.at("t")[i].get<double>(), 1e-3);
}

}  // namespace

namespace {

TEST(SolveCli, SolvesLineProblemsWithNllAndItsRefinement) {
  // The 12 edges of a cube seen from a general pose; image lines through two pixels each.
  const double f = 600;
  const artrack_test_pose::Pose pose = artrack_test_pose::example();
  auto lines = [&](const std::vector<std::array<int, 2>>& pairs) {
    std::string object = "[", image = "[";
    for (size_t e = 0; e < pairs.size(); ++e) {
      double p[2][3], px[2][2];
      for (int s = 0; s < 2; ++s) {
        const int c = pairs[e][s];
        const double x[3] = {c & 1 ? 5.0 : -5.0, c & 2 ? 5.0 : -5.0, c & 4 ? 5.0 : -5.0};
        double q[3];
        for (int r = 0; r < 3; ++r)
          q[r] = pose.r[r][0] * x[0] + pose.r[r][1] * x[1] + pose.r[r][2] * x[2] + pose.t[r];
        for (int k = 0; k < 3; ++k) p[s][k] = x[k];
        px[s][0] = f * q[0] / q[2] + 320;
        px[s][1] = f * q[1] / q[2] + 240;
      }
      if (e) object += ",", image += ",";
      object += "[" + std::to_string(p[0][0]) + "," + std::to_string(p[0][1]) + "," +
                std::to_string(p[0][2]) + "," + std::to_string(p[1][0]) + "," +
                std::to_string(p[1][1]) + "," + std::to_string(p[1][2]) + "]";
      image += "[" + std::to_string(px[0][0]) + "," + std::to_string(px[0][1]) + "," +
               std::to_string(px[1][0]) + "," + std::to_string(px[1][1]) + "]";
    }
    return std::pair<std::string, std::string>{object + "]", image + "]"};
  };
  const auto [object, image] = lines({{0, 1}, {1, 3}, {3, 2}, {2, 0}, {4, 5}, {5, 7},
                                      {7, 6}, {6, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}});
  for (const char* method : {"nll", "nll+oi", "auto"}) {
    const std::string input =
        std::string(R"({"camera": {"fx": 600, "fy": 600, "cx": 320, "cy": 240},
      "method": ")") +
        method + R"(", "problems": [{"object_lines": )" + object + R"(, "image_lines": )" + image +
        "}]}";
    const RunResult r = run("solve", input);
    ASSERT_EQ(r.exit_code, 0) << method;
    const auto result = nlohmann::json::parse(r.out).at("results").at(0);
    ASSERT_EQ(result.at("status"), "ok") << method << " " << result.dump();
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(result.at("t")[i].get<double>(), pose.t[i], 1e-3) << method;
    EXPECT_LT(result.at("reprojection_rms_px").get<double>(), 0.01) << method;
    EXPECT_EQ(result.at("lines_used"), 12);
  }
  // With an assumed noise, NLL's predicted error (sec. 3.1) comes with the result; for six
  // face diagonals (six directions: the cube's edges run in three parallel families, which
  // leave M a larger kernel and the prediction undefined).
  const auto [diagonals, diagonal_image] = lines({{0, 3}, {1, 2}, {0, 5}, {1, 4}, {0, 6}, {2, 4}});
  const RunResult predicted = run("solve", R"({"camera": {"fx": 600, "fy": 600, "cx": 320,
    "cy": 240}, "method": "nll", "options": {"assumed_noise_px": 1.0},
    "problems": [{"object_lines": )" + diagonals + R"(, "image_lines": )" + diagonal_image + "}]}");
  ASSERT_EQ(predicted.exit_code, 0);
  const auto with_error = nlohmann::json::parse(predicted.out).at("results").at(0);
  ASSERT_TRUE(with_error.contains("predicted_error")) << with_error.dump();
  EXPECT_GT(with_error.at("predicted_error").get<double>(), 0.0);
  // A point method on a line problem is that problem's error, not the batch's.
  const RunResult bad = run("solve", R"({"camera": {"fx": 600, "fy": 600}, "method": "posit",
    "problems": [{"object_lines": )" + object +
                                         R"(, "image_lines": )" + image + "}]}");
  ASSERT_EQ(bad.exit_code, 0);
  EXPECT_EQ(nlohmann::json::parse(bad.out).at("results").at(0).at("status"), "invalid_input");
}

}  // namespace

namespace {

TEST(SolveCli, MatchProblemsReportTheAssignment) {
  // Appendix A's cube seen by POSIT's example is symmetric; use an asymmetric object instead:
  // six points, projected with f = 760 from (0, 0, 60), the image list shuffled plus one extra.
  const double obj[6][3] = {{0, 0, 0}, {10, 0, 1}, {3, 9, 2}, {1, 2, 10}, {8, 7, 6}, {5, 1, 8}};
  const int order[7] = {3, 6, 0, 5, 1, 4, 2};  // image slot k holds model point order[k] (6: extra)
  std::string object = "[", image = "[";
  for (int i = 0; i < 6; ++i)
    object += std::string(i ? "," : "") + "[" + std::to_string(obj[i][0]) + "," +
              std::to_string(obj[i][1]) + "," + std::to_string(obj[i][2]) + "]";
  for (int k = 0; k < 7; ++k) {
    double u = 140, v = -120;  // the extra point
    if (order[k] < 6) {
      const double* p = obj[order[k]];
      u = 760 * p[0] / (60 + p[2]);
      v = 760 * p[1] / (60 + p[2]);
    }
    image += std::string(k ? "," : "") + "[" + std::to_string(u) + "," + std::to_string(v) + "]";
  }
  object += "]";
  image += "]";
  const RunResult r = run("solve", R"({"camera": {"fx": 760, "fy": 760}, "problems": [
      {"match": true, "object_points": )" +
                                       object + R"(, "image_points": )" + image + "}]}");
  ASSERT_EQ(r.exit_code, 0);
  const auto result = nlohmann::json::parse(r.out).at("results").at(0);
  ASSERT_EQ(result.at("status"), "ok") << result.dump();
  const std::vector<int> expected = {2, 4, 6, 0, 5, 3};  // image index of each model point
  EXPECT_EQ(result.at("assignment").get<std::vector<int>>(), expected);
  EXPECT_NEAR(result.at("t")[2].get<double>(), 60.0, 1e-3);
  EXPECT_TRUE(result.contains("deformation"));
}

}  // namespace

namespace {

TEST(SolveCli, NplReportsItsPredictedErrorForAnAssumedNoiseLevel) {
  const std::string input = std::string(R"({"camera": {"fx": 760, "fy": 760}, "method": "npl+oi",
    "options": {"assumed_noise_px": 1.0}, "problems": [{)") +
                            kCube + "," + kCubeImage + "}]}";
  const RunResult r = run("solve", input);
  ASSERT_EQ(r.exit_code, 0);
  const auto result = nlohmann::json::parse(r.out).at("results").at(0);
  ASSERT_EQ(result.at("status"), "ok") << result.dump();
  ASSERT_TRUE(result.contains("predicted_error"));
  EXPECT_GT(result.at("predicted_error").get<double>(), 0.0);
  EXPECT_LT(result.at("predicted_error").get<double>(), 0.5);
  const RunResult bad = run("solve", R"({"camera": {"fx": 760, "fy": 760},
    "options": {"assumed_noise_px": -1}, "problems": []})",
                            true);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.out.find("options.assumed_noise_px"), std::string::npos);
}

}  // namespace
