// End-to-end tests of `artrack overlay`: the real executable on the bundled sample and on
// broken inputs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "common/silhouette.hpp"
#include "cli_helpers.hpp"

#include "artrack/core/camera.hpp"
#include "artrack/core/metrics.hpp"

namespace {

using namespace artrack::testing::cli;

std::vector<artrack::Pose> ground_truth() {
  std::vector<artrack::Pose> poses;
  const auto rows = read_csv(kData + "/sample/ground_truth.csv");
  for (size_t i = 1; i < rows.size(); ++i) {
    auto v = [&](int k) { return std::stod(rows[i][k]); };
    poses.emplace_back(artrack::rotation_from_rodrigues(artrack::Vec3(v(2), v(3), v(4))),
                       artrack::Vec3(v(5), v(6), v(7)));
  }
  return poses;
}

// The main job with no arguments: the bundled sample in, out/ written in the working folder.
class BundledSample : public ::testing::Test {
 protected:
  // ctest runs each test in its own process, in parallel: one folder per process.
  static void SetUpTestSuite() {
    dir_ = fresh_dir("sample_" + std::to_string(getpid()));
    run_ = run_in(dir_, "overlay --no-progress");
  }
  static fs::path dir_;
  static CliRun run_;
};
fs::path BundledSample::dir_;
CliRun BundledSample::run_;

TEST_F(BundledSample, WritesOneFramePerInputFrameAtTheInputSizeAndRate) {
  ASSERT_EQ(run_.exit_code, 0) << run_.output;
  cv::Size size;
  double fps = 0;
  EXPECT_EQ(count_frames((dir_ / "out/overlay.mp4").string(), &size, &fps),
            count_frames(kData + "/sample/sample.mp4"));
  EXPECT_EQ(count_frames((dir_ / "out/overlay.mp4").string()), 300);
  EXPECT_EQ(size, cv::Size(640, 480));
  EXPECT_NEAR(fps, 30.0, 1e-6);
  EXPECT_FALSE(fs::exists(dir_ / "out/overlay.partial.mp4"));
}

// Measured on the sample: rotation within 0.12 deg and translation within 0.18 mm of the truth
// in every frame (mean 0.02 deg, 0.03 mm; the board is 13 cm across, 30-55 cm away).
TEST_F(BundledSample, PosesMatchTheGroundTruth) {
  ASSERT_EQ(run_.exit_code, 0) << run_.output;
  const auto rows = read_csv(dir_ / "out/poses.csv");
  const auto truth = ground_truth();
  ASSERT_EQ(rows.size(), truth.size() + 1);
  EXPECT_EQ(rows[0][0], "frame");
  double worst_rot = 0, worst_trans = 0;
  for (size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i][2], "board");
    ASSERT_EQ(rows[i][3], "ok") << "frame " << rows[i][0];
    const artrack::Pose pose(
        artrack::rotation_from_rodrigues(
            artrack::Vec3(std::stod(rows[i][5]), std::stod(rows[i][6]), std::stod(rows[i][7]))),
        artrack::Vec3(std::stod(rows[i][8]), std::stod(rows[i][9]), std::stod(rows[i][10])));
    const artrack::Pose& t = truth[std::stoul(rows[i][0])];
    worst_rot = std::max(worst_rot, artrack::rotation_error_rad(t.rotation, pose.rotation));
    worst_trans = std::max(worst_trans, (t.translation - pose.translation).norm());
    EXPECT_LT(std::stod(rows[i][11]), 0.5) << "reprojection RMS px, frame " << rows[i][0];
    EXPECT_EQ(rows[i][12], "16");
  }
  EXPECT_LT(worst_rot * 180 / M_PI, 0.25);
  EXPECT_LT(worst_trans, 0.0005);
}

TEST_F(BundledSample, BoxEdgesLandWhereThePinholeProjectionPutsThem) {
  ASSERT_EQ(run_.exit_code, 0) << run_.output;
  // The big box's top edges are white, 2 px wide, drawn over its texture; its top corners,
  // projected with the true pose, must be on white pixels of the output.
  artrack::Camera camera;
  camera.fx = camera.fy = 600;
  camera.cx = 319.5;
  camera.cy = 239.5;
  const auto truth = ground_truth();
  cv::VideoCapture capture((dir_ / "out/overlay.mp4").string(), cv::CAP_FFMPEG);
  cv::Mat frame;
  int checked = 0, visible = 0;
  for (int index = 0; capture.read(frame); ++index) {
    if (index % 50 != 0) continue;
    // The small box standing on the big one may hide a corner in oblique views.
    std::vector<cv::Point2f> small_box, hull;
    for (int k = 0; k < 8; ++k) {
      const artrack::Vec2 q =
          camera.project(truth[index] * artrack::Vec3(k & 1 ? 0.015 : -0.015,
                                                      k & 2 ? 0.015 : -0.015, k & 4 ? 0.09 : 0.06));
      small_box.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()));
    }
    cv::convexHull(small_box, hull);
    for (double x : {-0.03, 0.03})
      for (double y : {-0.03, 0.03}) {
        const artrack::Vec2 p = camera.project(truth[index] * artrack::Vec3(x, y, 0.06));
        if (cv::pointPolygonTest(hull,
                                 cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y())),
                                 true) > -3) {
          ++checked;  // hidden (or nearly) behind the small box
          continue;
        }
        const cv::Vec3b px = frame.at<cv::Vec3b>(static_cast<int>(std::lround(p.y())),
                                                 static_cast<int>(std::lround(p.x())));
        EXPECT_GT(std::min({px[0], px[1], px[2]}), 170)
            << "frame " << index << " corner " << x << "," << y;
        ++checked;
        ++visible;
      }
  }
  EXPECT_EQ(checked, 24);
  EXPECT_GE(visible, 16);
}

TEST_F(BundledSample, TimingReportHasEveryStageAndTheSummary) {
  ASSERT_EQ(run_.exit_code, 0) << run_.output;
  std::ifstream file(dir_ / "out/timing.json");
  const auto report = nlohmann::json::parse(file);
  EXPECT_EQ(report.at("frames").size(), 300u);
  const auto& summary = report.at("summary");
  EXPECT_EQ(summary.at("frames"), 300);
  EXPECT_GT(summary.at("fps").get<double>(), 0);
  for (const char* stage : {"decode", "detect", "pose", "render", "composite", "encode", "latency"})
    for (const char* stat : {"mean", "p50", "p90", "p99", "max"})
      EXPECT_TRUE(summary.at("steady_state_ms").at(stage).contains(stat)) << stage << " " << stat;
  EXPECT_TRUE(summary.at("first_frame").contains("render_ms"));
  EXPECT_FALSE(report.at("renderer").get<std::string>().empty());
}

TEST(OverlayCli, FrameRangeAndImageSequenceWithACorruptFrame) {
  const fs::path dir = fresh_dir("sequence");
  write_sample_frames(dir, 10, [](int i, cv::Mat&) { return i != 4; });
  const std::string common = " --calib " + kData + "/sample/calib.yml --scene " + kData +
                             "/sample/scene.json --no-progress";
  const CliRun r = run_in(dir, "overlay --video 'frames/%04d.png'" + common);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0004.png: cannot decode this frame; skipped"), std::string::npos)
      << r.output;
  EXPECT_EQ(count_frames((dir / "out/overlay.mp4").string()), 9);
  std::ifstream timing(dir / "out/timing.json");
  const auto report = nlohmann::json::parse(timing);
  EXPECT_EQ(report.at("corrupt_frames"), nlohmann::json::array({4}));

  const CliRun range = run_in(
      dir, "overlay --video " + kData +
               "/sample/sample.mp4 --frames 10:20 --out r.mp4 --poses r.csv --timing r.json" +
               common);
  ASSERT_EQ(range.exit_code, 0) << range.output;
  EXPECT_EQ(count_frames((dir / "r.mp4").string()), 10);
  const auto rows = read_csv(dir / "r.csv");
  ASSERT_EQ(rows.size(), 11u);
  EXPECT_EQ(rows[1][0], "10");
}

TEST(OverlayCli, BadInputExitsTwoNamesTheFileAndFieldAndLeavesNoOutput) {
  const fs::path dir = fresh_dir("bad");
  std::ofstream(dir / "fake.mp4") << "not a video at all";
  std::ofstream(dir / "calib_missing.yml")
      << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n";
  std::ofstream(dir / "calib_small.yml")
      << "%YAML:1.0\n---\nimage_width: 320\nimage_height: 240\ncamera_matrix: !!opencv-matrix\n"
         "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 300., 0., 160., 0., 300., 120., 0., 0., 1. "
         "]\n";
  std::ofstream(dir / "scene_bad.json")
      << R"({"targets": [{"name": "b", "type": "tag", "id": 0, "size": -1}]})";
  std::ofstream(dir / "scene_object.json")
      << R"({"targets": [{"name": "b", "type": "tag", "id": 0, "size": 0.05}],
            "objects": [{"type": "box", "target": "nothing", "size": [1, 1, 1]}]})";
  const std::string cube = R"({"name": "c", "type": "corner_object",
      "points": [[0,0,0],[1,0,0],[1,1,0],[0,1,0],[0,0,1]], "faces": [[0,1,2,3]],
      "initial_pose": {"position": [0, 0, 5]}, )";
  std::ofstream(dir / "scene_edges.json") << R"({"targets": [)" << cube << R"("edges": "some"}]})";
  std::ofstream(dir / "scene_nothing.json")
      << R"({"targets": [)" << cube << R"("use_points": false}]})";
  std::ofstream(dir / "scene_edge_pose.json")
      << R"({"targets": [)" << cube << R"("edges": "all", "edge_pose": "posit"}]})";
  std::ofstream(dir / "scene_faces.json")
      << R"({"targets": [)" << cube << R"("face_appear_deg": 80, "face_disappear_deg": 70}]})";
  const std::string video = " --video " + kData + "/sample/sample.mp4";
  const std::string calib = " --calib " + kData + "/sample/calib.yml";
  const std::string scene = " --scene " + kData + "/sample/scene.json";
  struct Case {
    std::string args, fragment;
  };
  const std::vector<Case> cases = {
      {"--video missing.mp4" + calib + scene, "missing.mp4: no such file"},
      {"--video fake.mp4" + calib + scene, "fake.mp4: cannot open as a video"},
      {video + " --calib calib_missing.yml" + scene,
       "calib_missing.yml: camera_matrix: is missing"},
      {video + " --calib calib_small.yml" + scene, "does not match the video's 640x480"},
      {video + calib + " --scene scene_bad.json", "scene_bad.json: targets[0].size: must be > 0"},
      {video + calib + " --scene scene_object.json",
       "scene_object.json: objects[0].target: names no target"},
      {video + calib + " --scene scene_edges.json",
       "scene_edges.json: targets[0].edges: must be outline, all or none"},
      {video + calib + " --scene scene_nothing.json",
       "scene_nothing.json: targets[0].use_points: false needs \"edges\""},
      {video + calib + " --scene scene_edge_pose.json",
       "scene_edge_pose.json: targets[0].edge_pose: must be oi or nll"},
      {video + calib + " --scene scene_faces.json",
       "scene_faces.json: targets[0].face_appear_deg: needs 0 < face_appear_deg <= "},
      {video + calib + scene + " --quad-decimate 0", "quad_decimate"},
      {video + calib + scene + " --frames 5:2", "--frames"},
  };
  for (const Case& c : cases) {
    const CliRun r = run_in(dir, "overlay --no-progress " + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.fragment), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(dir / "out/overlay.mp4")) << c.args;
    EXPECT_FALSE(fs::exists(dir / "out/overlay.partial.mp4")) << c.args;
    EXPECT_FALSE(fs::exists(dir / "out/poses.csv")) << c.args;
  }
}

TEST(OverlayCli, NoTargetEverSeenIsAFailure) {
  const fs::path dir = fresh_dir("blank");
  fs::create_directories(dir / "frames");
  const cv::Mat blank(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  for (int i = 0; i < 3; ++i)
    cv::imwrite((dir / "frames" / (std::to_string(i) + ".png")).string(), blank);
  const CliRun r = run_in(dir, "overlay --no-progress --video frames --calib " + kData +
                                   "/sample/calib.yml --scene " + kData + "/sample/scene.json");
  // Its own exit code (a batch does not retry it), the outputs written all the same.
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("no target was seen"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("no tag36h11 tag was found either"), std::string::npos) << r.output;
  const auto rows = read_csv(dir / "out/poses.csv");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[1][3], "not_seen");
}

// A scene waiting for other ids than the print's: the message names the ids that were found.
TEST(OverlayCli, NoTargetSeenNamesTheTagIdsThatWereSeen) {
  const fs::path dir = fresh_dir("other_ids");
  std::ofstream(dir / "scene.json")
      << R"({"targets": [{"name": "far", "type": "tag", "id": 300, "size": 0.05}]})";
  const CliRun r = run_in(dir, "overlay --no-progress --frames 0:5 --no-video --scene scene.json "
                               "--video " + kData + "/sample/sample.mp4 --calib " + kData +
                               "/sample/calib.yml");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("tag36h11 tags found: 0 (5 frames), 1 (5 frames), 2 (5 frames), 3 (5 "
                          "frames); the scene's tag targets are far 300"),
            std::string::npos)
      << r.output;
}

}  // namespace

namespace {

// "Every tag of a family is its own target": the sample's four tags become four targets with
// their own poses, each of which agrees with the board's ground truth through its placement.
TEST(OverlayCli, EveryTagOfAFamilyIsItsOwnTarget) {
  const fs::path dir = fresh_dir("family");
  std::ofstream(dir / "scene.json") << R"({
    "targets": [{"name": "loose", "type": "tag_family", "family": "tag36h11",
                 "default_size": 0.05, "sizes": {"99": 0.2}}],
    "objects": [{"type": "box", "target": "loose", "size": [0.02, 0.02, 0.02]},
                {"type": "box", "target": "loose/2", "size": [0.03, 0.03, 0.01]}]})";
  const CliRun r =
      run_in(dir, "overlay --no-progress --frames 0:30 --scene scene.json --calib " + kData +
                      "/sample/calib.yml --video " + kData + "/sample/sample.mp4");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = read_csv(dir / "out/poses.csv");
  const auto truth = ground_truth();
  ASSERT_EQ(rows.size(), 1 + 30 * 4u);
  for (size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i][3], "ok");
    const int id = std::stoi(rows[i][2].substr(rows[i][2].find('/') + 1));
    ASSERT_EQ(rows[i][2], "loose/" + std::to_string(id));
    ASSERT_EQ(rows[i][12], "4");
    // The tag's centre in the camera frame, from the board's truth and the tag's placement.
    const artrack::Vec3 centre(id % 2 ? 0.04 : -0.04, id < 2 ? 0.04 : -0.04, 0);
    const artrack::Vec3 expected = truth[std::stoul(rows[i][0])] * centre;
    const artrack::Vec3 t(std::stod(rows[i][8]), std::stod(rows[i][9]), std::stod(rows[i][10]));
    EXPECT_LT((t - expected).norm(), 0.005) << rows[i][2] << " frame " << rows[i][0];
  }
}

}  // namespace

namespace {

// Tracking marks: a target that leaves the view is "lost" on the first frame without it and
// "reacquired" when it comes back; the timing report counts both and gives jitter and flips.
// Per frame, NPL's predicted error (Ansar & Daniilidis 2003 sec. 3.2) at an assumed noise: a
// first-order bound, so it scales with the noise exactly; the core's tests check it against real
// errors.
TEST(OverlayCli, PredictedErrorPerFrameAtAnAssumedNoise) {
  const fs::path dir = fresh_dir("predicted");
  ASSERT_EQ(run_in(dir, "overlay --no-progress --frames 0:20 --assumed-noise-px 0.5 --poses "
                        "half.csv").exit_code, 0);
  ASSERT_EQ(run_in(dir, "overlay --no-progress --frames 0:20 --assumed-noise-px 1 --poses "
                        "one.csv").exit_code, 0);
  ASSERT_EQ(run_in(dir, "overlay --no-progress --frames 0:20 --poses off.csv").exit_code, 0);
  const auto half = read_csv(dir / "half.csv"), one = read_csv(dir / "one.csv"),
             off = read_csv(dir / "off.csv");
  ASSERT_EQ(half.size(), 21u);
  const size_t column = std::find(one[0].begin(), one[0].end(), "predicted_error") - one[0].begin();
  ASSERT_LT(column, one[0].size());
  for (size_t i = 1; i < half.size(); ++i) {
    ASSERT_EQ(half[i][3], "ok");
    const double a = std::stod(half[i][column]), b = std::stod(one[i][column]);
    EXPECT_GT(a, 0);
    EXPECT_NEAR(b / a, 2.0, 0.01);
    ASSERT_EQ(off[i].size(), 16u);
    EXPECT_EQ(off[i][column], "");  // empty without --assumed-noise-px
  }
}

TEST(OverlayCli, LostAndReacquiredTargetsAreMarked) {
  const fs::path dir = fresh_dir("tracking");
  write_sample_frames(dir, 10, [](int i, cv::Mat& frame) {
    if (i == 5 || i == 6) frame.setTo(cv::Scalar(128, 128, 128));  // the board leaves the view
    return true;
  });
  const CliRun r = run_in(dir, "overlay --no-progress --video frames --calib " + kData +
                                   "/sample/calib.yml --scene " + kData + "/sample/scene.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = read_csv(dir / "out/poses.csv");
  ASSERT_EQ(rows.size(), 11u);
  EXPECT_EQ(rows[0][13], "track");
  const std::vector<std::string> expected = {"acquired", "tracked", "tracked", "tracked",
                                             "tracked",  "lost",    "",        "reacquired",
                                             "tracked",  "tracked"};
  for (size_t i = 0; i < expected.size(); ++i)
    EXPECT_EQ(rows[i + 1][13], expected[i]) << "frame " << i;
  std::ifstream timing(dir / "out/timing.json");
  const auto board = nlohmann::json::parse(timing).at("targets").at("board");
  EXPECT_EQ(board.at("acquisitions"), 2);
  EXPECT_EQ(board.at("reacquisitions"), 1);
  EXPECT_EQ(board.at("losses"), 1);
  EXPECT_EQ(board.at("flips"), 0);
  EXPECT_GE(board.at("jitter_rotation_deg").get<double>(), 0.0);
}

}  // namespace

namespace {

// ViSP's mbt/cube recording (Debian visp-images-data, GPL-2, read in place), all 218 frames,
// from ViSP's first pose: the cube's corners by the POS-deformation correspondence and OI,
// refined on its outline edges (scene_corners.json), and the outline edges alone (scene.json).
// There is no ground truth; each pose is scored against the image alone (tests/common/
// silhouette.hpp: the projected outline's distance to the frame's Canny edges). Measured
// (cube_bench, same score): ours 0.79-0.80 px on average, ViSP's own tracker 0.95 px.
constexpr double kMeanSilhouettePx = 0.9;  // ViSP's tracker: 0.95 on the same frames
constexpr double kOffOutlinePx = 2.5;
void expect_the_visp_cube_tracked(const std::string& scene, const std::string& method) {
  const std::string frames = "/usr/share/visp-images-data/ViSP-images/mbt/cube/image%04d.pgm";
  if (!fs::exists("/usr/share/visp-images-data/ViSP-images/mbt/cube/image0000.pgm"))
    GTEST_SKIP() << "Debian visp-images-data is not installed";
  const fs::path dir = fresh_dir("visp_cube_" + scene);
  // The search bounded by its basis count, not the clock: the same run under a sanitizer.
  auto json = nlohmann::json::parse(std::ifstream(kData + "/visp_cube/" + scene + ".json"));
  json["targets"][0]["search_budget_ms"] = 0;
  std::ofstream(dir / "scene.json") << json.dump();
  const CliRun r = run_in(dir, "overlay --no-progress --video '" + frames + "' --calib " + kData +
                                   "/visp_cube/calib.yml --scene scene.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = read_csv(dir / "out/poses.csv");
  ASSERT_EQ(rows.size(), 219u);
  artrack::Camera camera;
  camera.fx = 547.7367575;
  camera.fy = 542.0744058;
  camera.cx = 338.7036994;
  camera.cy = 234.5083345;
  const double h = 0.084;
  const std::vector<artrack::Vec3> corners = {{0, 0, 0}, {-h, 0, 0}, {-h, h, 0}, {0, h, 0},
                                              {0, 0, h}, {-h, 0, h}, {-h, h, h}, {0, h, h}};
  int ok = 0, with_method = 0, off = 0;
  double sum = 0;
  // The evidence score each verdict rests on: in 0..1 on every posed row, at least the default
  // min_confidence (0.7) wherever the pose is drawn.
  const size_t confidence = std::find(rows[0].begin(), rows[0].end(), "confidence") - rows[0].begin();
  ASSERT_LT(confidence, rows[0].size());
  for (size_t i = 1; i < rows.size(); ++i) {
    if (rows[i][3] != "ok") continue;
    ++ok;
    const double c = std::stod(rows[i][confidence]);
    EXPECT_TRUE(c >= 0 && c <= 1) << "row " << i;
    if (rows[i][13] != "uncertain") {
      EXPECT_GE(c, 0.7) << "row " << i;
    }
    with_method += rows[i][4] == method;
    const artrack::Pose pose(
        artrack::rotation_from_rodrigues(
            artrack::Vec3(std::stod(rows[i][5]), std::stod(rows[i][6]), std::stod(rows[i][7]))),
        artrack::Vec3(std::stod(rows[i][8]), std::stod(rows[i][9]), std::stod(rows[i][10])));
    char name[32];
    std::snprintf(name, sizeof name, "image%04zu.pgm", i - 1);
    const cv::Mat gray = cv::imread(
        "/usr/share/visp-images-data/ViSP-images/mbt/cube/" + std::string(name), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty());
    const double d = artrack::testing::silhouette_px(camera, pose, corners,
                                                     artrack::testing::edge_distance(gray));
    sum += d;
    off += d > kOffOutlinePx;
  }
  EXPECT_GE(ok, 215);  // measured: 218 of 218
  EXPECT_GE(with_method, 150);
  EXPECT_LT(sum / ok, kMeanSilhouettePx);
  EXPECT_LE(off, 5);  // frames whose outline is off the image's edges
}

TEST(OverlayCli, TracksTheVispCubeFromItsCornersRefinedOnItsOutline) {
  expect_the_visp_cube_tracked("scene_corners", "match+oi+edges");
}

TEST(OverlayCli, TracksTheVispCubeFromItsOutlineEdges) {
  expect_the_visp_cube_tracked("scene", "edges+oi");
}

// Without an initial pose (scene_search.json): the whole first frame is searched and the cube
// found there (measured: in frame 0, 26-28 ms; then tracked through all 218 frames, within 3 px
// of the run from the initial pose on 217, up to the cube's symmetry: its pose is one of the 24
// that look alike). The silhouette check does not depend on which of them it is.
TEST(OverlayCli, FindsTheVispCubeWithoutAnInitialPose) {
  expect_the_visp_cube_tracked("scene_search", "edges+oi");
  if (HasFatalFailure() || IsSkipped()) return;
  const auto rows = read_csv((fs::path(::testing::TempDir()) / "artrack_overlay_visp_cube_scene_search") / "out/poses.csv");
  ASSERT_GT(rows.size(), 1u);
  EXPECT_EQ(rows[1][13], "acquired");
  const auto timing =
      nlohmann::json::parse(std::ifstream((fs::path(::testing::TempDir()) / "artrack_overlay_visp_cube_scene_search") / "out/timing.json"));
  EXPECT_EQ(timing["targets"]["cube"]["search"]["found"], 1);
  EXPECT_EQ(timing["targets"]["cube"]["acquisitions"], 1);
}

// --draw-evidence marks the edge points each pose rests on: blue dots on the cube's outline.
TEST(OverlayCli, DrawEvidenceMarksTheEdgePointsFound) {
  const std::string frames = "/usr/share/visp-images-data/ViSP-images/mbt/cube/image%04d.pgm";
  if (!fs::exists("/usr/share/visp-images-data/ViSP-images/mbt/cube/image0000.pgm"))
    GTEST_SKIP() << "Debian visp-images-data is not installed";
  const fs::path dir = fresh_dir("evidence");
  const std::string args = "overlay --no-progress --frames 0:3 --codec MJPG --video '" + frames +
                           "' --calib " + kData + "/visp_cube/calib.yml --scene " + kData +
                           "/visp_cube/scene.json";
  ASSERT_EQ(run_in(dir, args + " --out plain.avi").exit_code, 0);
  ASSERT_EQ(run_in(dir, args + " --draw-evidence --out marked.avi").exit_code, 0);
  cv::VideoCapture plain((dir / "plain.avi").string()), marked((dir / "marked.avi").string());
  cv::Mat a, b;
  ASSERT_TRUE(plain.read(a) && marked.read(b));
  std::vector<cv::Mat> gained;  // per channel, what the marked frame gained (saturating)
  cv::split(b - a, gained);
  EXPECT_GT(cv::countNonZero(gained[0] > 40), 300);  // blue; measured: 1027 pixels of dots
}

}  // namespace

namespace {

// DeMenthon's light sources (DeMenthon & Davis 1995 sec. 17): six bright spots of a rigid 3D
// constellation, unlabeled, tracked over a sequence from the first pose by the POS-deformation
// correspondence.
TEST(OverlayCli, TracksAConstellationOfLightSourcesFromUnlabeledSpots) {
  const fs::path dir = fresh_dir("leds");
  fs::create_directories(dir / "frames");
  const std::vector<artrack::Vec3> leds = {{0, 0, 0},       {0.1, 0, 0.01},     {0.02, 0.09, 0},
                                           {0, 0.01, 0.08}, {0.07, 0.06, 0.05}, {0.05, -0.02, 0.1}};
  artrack::Camera camera;
  camera.fx = camera.fy = 700;
  camera.cx = 319.5;
  camera.cy = 239.5;
  std::vector<artrack::Pose> truth;
  for (int f = 0; f < 40; ++f) {
    const double a = 0.02 * f;
    const artrack::Pose pose(
        artrack::rotation_from_rodrigues(artrack::Vec3(0.3 + a, -0.4 + 0.5 * a, 0.2)),
        artrack::Vec3(-0.05 + 0.002 * f, -0.04, 0.6 + 0.004 * f));
    truth.push_back(pose);
    cv::Mat image(480, 640, CV_32F, cv::Scalar(20));
    for (const auto& p : leds) {
      const artrack::Vec2 c = camera.project(pose * p);
      for (int y = static_cast<int>(c.y()) - 8; y <= static_cast<int>(c.y()) + 8; ++y)
        for (int x = static_cast<int>(c.x()) - 8; x <= static_cast<int>(c.x()) + 8; ++x)
          image.at<float>(y, x) += static_cast<float>(
              220 * std::exp(-((x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y())) / 8.0));
    }
    cv::Mat gray;
    image.convertTo(gray, CV_8U);
    char name[32];
    std::snprintf(name, sizeof name, "frames/%04d.png", f);
    cv::imwrite((dir / name).string(), gray);
  }
  nlohmann::json scene;
  nlohmann::json points = nlohmann::json::array();
  for (const auto& p : leds) points.push_back({p.x(), p.y(), p.z()});
  const artrack::Vec3 r0 = artrack::rodrigues_from_rotation(truth[0].rotation);
  scene["targets"] = nlohmann::json::array(
      {{{"name", "mouse"},
        {"type", "corner_object"},
        {"detector", "bright_blobs"},
        {"points", points},
        {"faces", nlohmann::json::array()},
        {"initial_pose",
         {{"position",
           {truth[0].translation.x(), truth[0].translation.y(), truth[0].translation.z()}},
          {"rotation", {r0.x(), r0.y(), r0.z()}}}}}});
  scene["objects"] =
      nlohmann::json::array({{{"type", "box"}, {"target", "mouse"}, {"size", {0.02, 0.02, 0.02}}}});
  std::ofstream(dir / "scene.json") << scene.dump(1);
  std::ofstream(dir / "calib.yml")
      << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
         "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 700., 0., 319.5, 0., 700., 239.5, 0., 0., "
         "1. ]\n";
  const CliRun r =
      run_in(dir, "overlay --no-progress --video frames --calib calib.yml --scene scene.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = read_csv(dir / "out/poses.csv");
  ASSERT_EQ(rows.size(), 41u);
  for (size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i][3], "ok") << "frame " << rows[i][0];
    const artrack::Vec3 t(std::stod(rows[i][8]), std::stod(rows[i][9]), std::stod(rows[i][10]));
    const artrack::Vec3 rv(std::stod(rows[i][5]), std::stod(rows[i][6]), std::stod(rows[i][7]));
    const auto& g = truth[std::stoul(rows[i][0])];
    EXPECT_LT((t - g.translation).norm(), 0.002) << "frame " << rows[i][0];
    EXPECT_LT(artrack::rotation_error_rad(g.rotation, artrack::rotation_from_rodrigues(rv)), 0.01);
  }
}

}  // namespace

namespace {

struct TumPose {
  double time = 0;
  artrack::Vec3 position;
  Eigen::Quaterniond orientation;
};

// Reads a TUM trajectory as evo and the TUM RGB-D tools do: '#' lines are comments, every other
// line is exactly `timestamp tx ty tz qx qy qz qw`.
std::vector<TumPose> read_tum(const fs::path& path) {
  std::ifstream file(path);
  std::vector<TumPose> poses;
  std::string line;
  while (std::getline(file, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    TumPose p;
    double q[4];
    in >> p.time >> p.position.x() >> p.position.y() >> p.position.z() >> q[0] >> q[1] >> q[2] >>
        q[3];
    std::string rest;
    EXPECT_TRUE(in && !(in >> rest)) << path << ": not 8 numbers: " << line;
    p.orientation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]);
    poses.push_back(p);
  }
  return poses;
}

// The TUM trajectory is the camera in the target's frame: the inverse of poses.csv's
// cam_from_target, one line per frame with a pose, at that frame's time; it agrees with the
// sample's ground truth as well as the poses do (0.25 deg, 0.5 mm in poses.csv's test).
TEST(OverlayCli, TumTrajectoryIsTheCameraInTheTargetFrame) {
  const fs::path dir = fresh_dir("tum");
  const CliRun r = run_in(dir, "overlay --no-progress --frames 0:40 --tum traj/camera.txt");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto tum = read_tum(dir / "traj/camera.txt");
  const auto rows = read_csv(dir / "out/poses.csv");
  const auto truth = ground_truth();
  ASSERT_EQ(tum.size(), 40u);
  ASSERT_EQ(rows.size(), 41u);
  for (size_t i = 0; i < tum.size(); ++i) {
    const auto& row = rows[i + 1];
    EXPECT_NEAR(tum[i].time, std::stod(row[1]), 1e-6);
    EXPECT_NEAR(tum[i].orientation.norm(), 1.0, 1e-6);
    EXPECT_GE(tum[i].orientation.w(), 0.0);
    const artrack::Pose cam_from_board(
        artrack::rotation_from_rodrigues(
            artrack::Vec3(std::stod(row[5]), std::stod(row[6]), std::stod(row[7]))),
        artrack::Vec3(std::stod(row[8]), std::stod(row[9]), std::stod(row[10])));
    const artrack::Pose board_from_cam = cam_from_board.inverse();
    EXPECT_LT((tum[i].position - board_from_cam.translation).norm(), 1e-6);
    EXPECT_LT(artrack::rotation_error_rad(tum[i].orientation.normalized().toRotationMatrix(),
                                          board_from_cam.rotation),
              1e-6);
    const artrack::Pose true_board_from_cam = truth[std::stoul(row[0])].inverse();
    EXPECT_LT((tum[i].position - true_board_from_cam.translation).norm(), 0.001) << i;
  }
}

// Several targets: one file per target seen, named <stem>_<target><ext>, '/' made '-'.
TEST(OverlayCli, TumTrajectoryPerTargetWhenTheSceneHasSeveral) {
  const fs::path dir = fresh_dir("tum_family");
  std::ofstream(dir / "scene.json") << R"({
    "targets": [{"name": "loose", "type": "tag_family", "family": "tag36h11",
                 "default_size": 0.05}], "objects": []})";
  const CliRun r =
      run_in(dir, "overlay --no-progress --frames 0:10 --scene scene.json --calib " + kData +
                      "/sample/calib.yml --video " + kData + "/sample/sample.mp4 --tum t.txt");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(fs::exists(dir / "t.txt"));
  for (int id = 0; id < 4; ++id) {
    const fs::path path = dir / ("t_loose-" + std::to_string(id) + ".txt");
    ASSERT_TRUE(fs::exists(path)) << path;
    EXPECT_EQ(read_tum(path).size(), 10u);
  }
  EXPECT_NE(r.output.find("t_loose-3.txt"), std::string::npos) << r.output;
}

}  // namespace

namespace {

// ViSP's own model file, loaded as it is ("model": ".../mbt/cube.cao"), tracks the recording
// exactly as the scene that spells out the same points and faces: poses.csv byte for byte.
TEST(OverlayCli, AVispModelFileTracksLikeTheSameModelSpelledOut) {
  const std::string visp = "/usr/share/visp-images-data/ViSP-images/mbt/";
  if (!fs::exists(visp + "cube.cao")) GTEST_SKIP() << "Debian visp-images-data is not installed";
  const fs::path dir = fresh_dir("visp_model_file");
  auto scene = nlohmann::json::parse(std::ifstream(kData + "/visp_cube/scene.json"));
  auto& target = scene["targets"][0];
  target.erase("points");
  target.erase("faces");
  target["model"] = visp + "cube.cao";
  std::ofstream(dir / "scene.json") << scene.dump(1);
  const std::string common = "overlay --no-progress --frames 0:80 --video '" + visp +
                             "cube/image%04d.pgm' --calib " + kData + "/visp_cube/calib.yml";
  const CliRun with_file = run_in(dir, common + " --scene scene.json --poses file.csv");
  ASSERT_EQ(with_file.exit_code, 0) << with_file.output;
  const CliRun spelled =
      run_in(dir, common + " --scene " + kData + "/visp_cube/scene.json --poses spelled.csv");
  ASSERT_EQ(spelled.exit_code, 0) << spelled.output;
  const auto a = read_csv(dir / "file.csv"), b = read_csv(dir / "spelled.csv");
  ASSERT_EQ(a.size(), 81u);
  EXPECT_EQ(a, b);
  // A bad model is bad input naming the scene, the field, and the model's file and line.
  std::ofstream(dir / "bad.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0\nf 1 2 3 4\n";
  target["model"] = "bad.obj";
  std::ofstream(dir / "scene.json") << scene.dump(1);
  const CliRun bad = run_in(dir, common + " --scene scene.json");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("targets[0].model: "), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("bad.obj:5: face 0: not planar"), std::string::npos) << bad.output;
}

}  // namespace

namespace {

// --- A CLI that never guesses (issue 24 item 3) ----------------------------------------------

std::string sample_video() { return " --video " + kData + "/sample/sample.mp4"; }
std::string sample_calib() { return " --calib " + kData + "/sample/calib.yml"; }
std::string sample_scene() { return " --scene " + kData + "/sample/scene.json"; }

// The bundled sample only with no input at all (BundledSample runs that); once one input is
// named, none is taken from the sample: a run without --scene used the sample's 5 cm board on
// a user's own tag and reported wrong poses with exit 0.
TEST(OverlayCli, AnInputNamedNeedsAllOfThemNoneComesFromTheSample) {
  const fs::path dir = fresh_dir("never_guess");
  const struct {
    std::string args, fragment;
  } cases[] = {
      {sample_video(), "missing --calib FILE and --scene FILE (or --tag-size S)"},
      {sample_video() + sample_calib(), "missing --scene FILE (or --tag-size S)"},
      {sample_scene(), "missing --video FILE and --calib FILE"},
      {" --tag-size 0.05", "missing --video FILE and --calib FILE"},
      {sample_video() + sample_calib() + sample_scene() + " --tag-size 0.05",
       "--tag-size and --scene: give one of them"},
      {sample_video() + sample_calib() + " --tag-size -1", "--tag-size"},
      {" --frames 0:2 --no-video --out x.mp4", "--no-video writes no video"},
  };
  for (const auto& c : cases) {
    const CliRun r = run_in(dir, "overlay --no-progress" + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.fragment), std::string::npos) << c.args << "\n" << r.output;
  }
  EXPECT_TRUE(fs::is_empty(dir));
}

// --tag-size S: every tag of the family is its own target, S wide; the sample's tags are 5 cm,
// so each tag's pose is the board's pose moved to the tag's place on the board.
TEST(OverlayCli, TagSizeTracksEveryTagOfTheFamilyWithoutASceneFile) {
  const fs::path dir = fresh_dir("tag_size");
  const CliRun r = run_in(dir, "overlay --no-progress --frames 0:10 --out-dir run --tag-size 0.05" +
                                   sample_video() + sample_calib());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = read_csv(dir / "run/poses.csv");
  ASSERT_EQ(rows.size(), 41u);  // 10 frames, 4 tags
  const auto truth = ground_truth();
  const std::map<std::string, artrack::Vec3> place = {{"tag36h11/0", {-0.04, 0.04, 0}},
                                                      {"tag36h11/1", {0.04, 0.04, 0}},
                                                      {"tag36h11/2", {-0.04, -0.04, 0}},
                                                      {"tag36h11/3", {0.04, -0.04, 0}}};
  std::set<std::string> targets;
  for (size_t i = 1; i < rows.size(); ++i) {
    targets.insert(rows[i][2]);
    ASSERT_EQ(rows[i][3], "ok") << rows[i][2] << " frame " << rows[i][0];
    const artrack::Vec3 t(std::stod(rows[i][8]), std::stod(rows[i][9]), std::stod(rows[i][10]));
    const artrack::Vec3 expected = truth[std::stoul(rows[i][0])] * place.at(rows[i][2]);
    EXPECT_LT((t - expected).norm(), 0.003) << rows[i][2] << " frame " << rows[i][0];
  }
  EXPECT_EQ(targets.size(), 4u);
  EXPECT_EQ(count_frames((dir / "run/overlay.mp4").string()), 10);
}

// --out-dir keeps every output together, and an output named relative goes inside it; --out
// alone takes the pose log and the timing report beside it (they went to ./out/, over an
// earlier run's, before).
TEST(OverlayCli, OutputsStayTogether) {
  const fs::path dir = fresh_dir("together");
  const CliRun r = run_in(dir, "overlay --no-progress --frames 0:5 --out-dir run1 --tum traj.txt");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* name : {"overlay.mp4", "poses.csv", "timing.json", "traj.txt"})
    EXPECT_TRUE(fs::is_regular_file(dir / "run1" / name)) << name;
  const CliRun beside = run_in(dir, "overlay --no-progress --frames 0:5 --out run2/o.mp4");
  ASSERT_EQ(beside.exit_code, 0) << beside.output;
  for (const char* name : {"o.mp4", "poses.csv", "timing.json"})
    EXPECT_TRUE(fs::is_regular_file(dir / "run2" / name)) << name;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

// --no-video: the same poses, nothing rendered or encoded, no video file.
TEST(OverlayCli, NoVideoWritesThePosesAndTheTimingOnly) {
  const fs::path dir = fresh_dir("no_video");
  const CliRun with = run_in(dir, "overlay --no-progress --frames 0:10 --out-dir with");
  ASSERT_EQ(with.exit_code, 0) << with.output;
  const CliRun without = run_in(dir, "overlay --no-progress --frames 0:10 --no-video --out-dir nv");
  ASSERT_EQ(without.exit_code, 0) << without.output;
  EXPECT_EQ(read_csv(dir / "nv/poses.csv"), read_csv(dir / "with/poses.csv"));
  EXPECT_EQ(std::vector<fs::path>(fs::directory_iterator(dir / "nv"), {}).size(), 2u);
  EXPECT_FALSE(fs::exists(dir / "nv/overlay.mp4"));
  const auto timing = nlohmann::json::parse(std::ifstream(dir / "nv/timing.json"));
  EXPECT_EQ(timing.at("renderer"), "none (no video)");
  EXPECT_EQ(timing.at("summary").at("steady_state_ms").at("render").at("max"), 0);
  EXPECT_EQ(without.output.find("overlay.mp4"), std::string::npos) << without.output;
}

TEST(OverlayCli, DidYouMeanForCommandsOptionsAndSceneFields) {
  const fs::path dir = fresh_dir("did_you_mean");
  std::ofstream(dir / "field.json")
      << R"({"targets": [{"name": "t", "type": "tag", "id": 0, "szie": 0.05}]})";
  std::ofstream(dir / "type.json")
      << R"({"targets": [{"name": "t", "type": "tag_bord", "tags": []}]})";
  std::ofstream(dir / "far.json")
      << R"({"targets": [{"name": "t", "type": "tag", "id": 0, "size": 0.05, "zzzzzzz": 1}]})";
  const std::string in = sample_video() + sample_calib();
  const struct {
    std::string args, fragment;
  } cases[] = {
      {"overlya", "artrack: unknown command overlya; did you mean overlay?"},
      {"sovle", "did you mean solve?"},
      {"overlay --vidoe x.mp4", "overlay: unknown option --vidoe; did you mean --video?"},
      {"overlay --tag-sise=0.05", "unknown option --tag-sise; did you mean --tag-size?"},
      {"overlay --no-vidoe", "did you mean --no-video?"},
      {"overlay --scene field.json" + in,
       "field.json: targets[0].szie: is not a known field; did you mean \"size\"?"},
      {"overlay --scene type.json" + in, "; did you mean \"tag_board\"?"},
  };
  for (const auto& c : cases) {
    const CliRun r = run_in(dir, c.args + " --no-progress");
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.fragment), std::string::npos) << c.args << "\n" << r.output;
  }
  // Nothing near: no guess offered.
  const CliRun far = run_in(dir, "overlay --no-progress --scene far.json" + in);
  EXPECT_EQ(far.exit_code, 2) << far.output;
  EXPECT_NE(far.output.find("zzzzzzz: is not a known field"), std::string::npos) << far.output;
  EXPECT_EQ(far.output.find("did you mean"), std::string::npos) << far.output;
}

// Progress off a terminal: a line for the first frame, then one every --progress-every
// seconds (0: every frame), `frame N/TOTAL (P %) F fps ~S s`.
TEST(OverlayCli, ProgressLinesWhenNotOnATerminal) {
  const fs::path dir = fresh_dir("progress");
  const std::regex line(R"(^frame (\d+)/20 \((\d+) %\) \d+ fps ~\d+ (s|min)$)");
  const auto progress_lines = [&](const CliRun& r) {
    std::vector<std::pair<int, int>> found;
    std::istringstream in(r.output);
    for (std::string l; std::getline(in, l);) {
      std::smatch m;
      if (std::regex_match(l, m, line)) found.emplace_back(std::stoi(m[1]), std::stoi(m[2]));
    }
    return found;
  };
  const CliRun every = run_in(dir, "overlay --frames 0:20 --no-video --progress-every 0");
  ASSERT_EQ(every.exit_code, 0) << every.output;
  const auto all = progress_lines(every);
  ASSERT_EQ(all.size(), 20u) << every.output;
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(all[i].first, i + 1);
    EXPECT_EQ(all[i].second, (i + 1) * 100 / 20);
  }
  // The default: the first frame at once, then every 5 s (20 lines would take 100 s).
  const CliRun sparse = run_in(dir, "overlay --frames 0:20 --no-video");
  ASSERT_EQ(sparse.exit_code, 0) << sparse.output;
  const auto some = progress_lines(sparse);
  ASSERT_GE(some.size(), 1u) << sparse.output;
  EXPECT_EQ(some[0], std::make_pair(1, 5));
  EXPECT_LT(some.size(), 20u) << sparse.output;
}

// On a terminal (script(1) gives the run one): one line rewritten in place with '\r', ending at
// the last frame.
TEST(OverlayCli, ProgressOnATerminalIsOneLineRewritten) {
  if (artrack::testing::run_shell("script --version >/dev/null 2>&1").exit_code != 0)
    GTEST_SKIP() << "script(1) (util-linux) is not installed";
  const fs::path dir = fresh_dir("progress_tty");
  const CliRun r = artrack::testing::run_shell(
      "cd '" + dir.string() + "' && script -qec '" + ARTRACK_EXECUTABLE +
      " overlay --frames 0:20 --no-video' /dev/null");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\rframe 1/20 (5 %) "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("\rframe 20/20 (100 %) "), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("\nframe "), std::string::npos) << r.output;
}

}  // namespace
