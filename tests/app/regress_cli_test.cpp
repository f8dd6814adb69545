// `artrack regress` on the golden set, and the regressions it must catch: a one-pixel shift of
// the principal point and a changed box colour.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "run_shell.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kData = ARTRACK_DATA_DIR;

using Result = artrack::testing::ShellResult;

Result artrack(const std::string& args) {
  return artrack::testing::run_shell(std::string(ARTRACK_EXECUTABLE) + " " + args + " 2>&1");
}

fs::path fresh(const std::string& name) {
  const fs::path dir =
      fs::path(::testing::TempDir()) / ("artrack_regress_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A one-entry manifest against copies of the real golden files, with the given inputs.
fs::path one_entry(const fs::path& dir, const std::string& calib, const std::string& scene) {
  nlohmann::json entry;
  entry["name"] = "sample_150";
  entry["video"] = kData + "/sample/sample.mp4";
  entry["frame"] = 150;
  entry["calib"] = calib;
  entry["scene"] = scene;
  // Golden files lie inside the manifest's folder (the default names, from the entry's name).
  fs::copy_file(kData + "/golden/sample_150.png", dir / "sample_150.png",
                fs::copy_options::overwrite_existing);
  fs::copy_file(kData + "/golden/sample_150.csv", dir / "sample_150.csv",
                fs::copy_options::overwrite_existing);
  nlohmann::json manifest;
  manifest["entries"] = nlohmann::json::array({entry});
  std::ofstream(dir / "manifest.json") << manifest.dump(1);
  return dir / "manifest.json";
}

TEST(Regress, TheGoldenSetPasses) {
  const fs::path dir = fresh("pass");
  const Result r = artrack("regress --out-dir " + dir.string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("6 passed, 0 failed"), std::string::npos) << r.output;
  const auto summary = nlohmann::json::parse(read(dir / "summary.json"));
  EXPECT_EQ(summary.at("entries").size(), 6u);
}

TEST(Regress, TheGoldenSetPassesWithTheEglBackendToo) {
  const fs::path dir = fresh("egl");
  const Result r = artrack("regress --gl-backend egl --out-dir " + dir.string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("6 passed, 0 failed"), std::string::npos) << r.output;
}

TEST(Regress, CatchesAOnePixelShiftOfThePrincipalPoint) {
  const fs::path dir = fresh("shift");
  std::string calib = read(kData + "/sample/calib.yml");
  // calib.yml holds cx = 319.5 as OpenCV writes it; move it by one pixel.
  const std::string cx = "3.1950000000000000e+02";
  const size_t at = calib.find(cx);
  ASSERT_NE(at, std::string::npos) << calib;
  calib.replace(at, cx.size(), "3.2050000000000000e+02");
  std::ofstream(dir / "calib.yml") << calib;
  const Result r =
      artrack("regress --out-dir " + (dir / "out").string() + " --manifest " +
              one_entry(dir, (dir / "calib.yml").string(), kData + "/sample/scene.json").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("FAIL"), std::string::npos) << r.output;
  const auto summary = nlohmann::json::parse(read(dir / "out/summary.json"));
  EXPECT_FALSE(summary.at("entries").at(0).at("pass").get<bool>());
}

TEST(Regress, CatchesAChangedBoxColourAndWritesADiffImage) {
  const fs::path dir = fresh("colour");
  auto scene = nlohmann::json::parse(read(kData + "/sample/scene.json"));
  // The sample's first box is (0.15, 0.55, 1.0): a green channel 0.2 brighter must be caught.
  scene["objects"][0]["color"] = {0.15, 0.75, 1.0};
  scene["objects"][0]["texture"] = kData + "/sample/texture.png";
  scene["objects"][2]["texture"] = kData + "/sample/texture.png";
  std::ofstream(dir / "scene.json") << scene.dump(1);
  const Result r =
      artrack("regress --out-dir " + (dir / "out").string() + " --manifest " +
              one_entry(dir, kData + "/sample/calib.yml", (dir / "scene.json").string()).string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("image:"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "out/sample_150_diff.png"));
  EXPECT_TRUE(fs::exists(dir / "out/sample_150_actual.png"));
}

TEST(Regress, UpdateRewritesTheGoldenFiles) {
  const fs::path dir = fresh("update");
  nlohmann::json entry;
  entry["name"] = "left07";
  entry["video"] = kData + "/opencv_left/left07.jpg";
  entry["calib"] = kData + "/opencv_left/left_intrinsics.yml";
  entry["scene"] = kData + "/golden/chessboard_scene.json";
  nlohmann::json manifest;
  manifest["entries"] = nlohmann::json::array({entry});
  std::ofstream(dir / "manifest.json") << manifest.dump(1);
  EXPECT_EQ(artrack("regress --out-dir " + dir.string() + " --manifest " +
                    (dir / "manifest.json").string())
                .exit_code,
            1);
  EXPECT_EQ(artrack("regress --update --out-dir " + dir.string() + " --manifest " +
                    (dir / "manifest.json").string())
                .exit_code,
            0);
  EXPECT_TRUE(fs::exists(dir / "left07.png"));
  EXPECT_EQ(read(dir / "left07.csv"), read(kData + "/golden/left07.csv"));
  EXPECT_EQ(artrack("regress --out-dir " + dir.string() + " --manifest " +
                    (dir / "manifest.json").string())
                .exit_code,
            0);
  EXPECT_EQ(artrack("regress --manifest /nonexistent/manifest.json").exit_code, 2);
}

}  // namespace
