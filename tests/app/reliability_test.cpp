// What a hostile or careless user does, and what artrack promises back (docs/REFERENCE.md, "Reliability"):
// bad input is exit 2 naming the file and field, nothing crashes or hangs, work is bounded,
// outputs are complete or absent, inputs are never overwritten, a signal stops a run cleanly.
// Each test here reproduced a crash, a hang or a data loss before the fix it guards.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "cli_helpers.hpp"
#include "sanitized.hpp"

namespace {

using namespace artrack::testing::cli;
using nlohmann::json;

// The sample's video and calibration, for a run that names its own scene (the CLI takes no
// input from the sample once one is named).
std::string sample_video_calib() {
  return " --video " + kData + "/sample/sample.mp4 --calib " + kData + "/sample/calib.yml";
}

std::string sample_args() {
  return " --calib " + kData + "/sample/calib.yml --scene " + kData + "/sample/scene.json";
}

std::string read_all(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Files in `dir` (recursively) whose names mark a temporary, partial output.
std::vector<std::string> leftovers(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); it != fs::recursive_directory_iterator();
       ++it)
    if (it->path().filename().string().find("partial") != std::string::npos)
      out.push_back(it->path().string());
  return out;
}

// A regress manifest in `dir` with one entry, frame 0 of the sample, its golden files (to be
// put beside it by the test) named after it: sample_000.png, sample_000.csv.
void write_sample_000_manifest(const fs::path& dir) {
  std::ofstream(dir / "manifest.json")
      << json{{"entries", {{{"name", "sample_000"}, {"video", kData + "/sample/sample.mp4"},
                            {"calib", kData + "/sample/calib.yml"},
                            {"scene", kData + "/sample/scene.json"}}}}}
             .dump();
}

CliRun solve_text(const fs::path& dir, const std::string& text) {
  std::ofstream(dir / "in.json") << text;
  return run_in(dir, "solve --input in.json");
}

// --- 1. Paths are never printf formats ----------------------------------------------------------

TEST(Reliability, SequencePatternsAreNeverPrintfFormats) {
  const fs::path dir = fresh_dir("rel_pattern");
  write_sample_frames(dir, 2, [](int, cv::Mat&) { return true; });
  for (const std::string bad : {"frames/%s.png", "frames/%n%n.png", "frames/%04d_%d.png",
                                "frames/%x.png", "frames/%999d.png"}) {
    const CliRun r = run_in(dir, "overlay --no-progress --video '" + bad + "'" + sample_args());
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find(bad), std::string::npos) << r.output;
  }
  // A literal '%' in a real file name, and '%%' in a pattern with no conversion: no loop.
  fs::copy_file(dir / "frames/0000.png", dir / "frames/50%.png");
  const auto start = std::chrono::steady_clock::now();
  const CliRun loop = run_in(dir, "overlay --no-progress --video 'frames/50%%.png'" + sample_args());
  EXPECT_EQ(loop.exit_code, 2) << loop.output;
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(20));
  const CliRun literal =
      run_in(dir, "overlay --no-progress --video 'frames/50%.png'" + sample_args());
  EXPECT_EQ(literal.exit_code, 0) << literal.output;
  const CliRun ok = run_in(dir, "overlay --no-progress --video 'frames/%04d.png'" + sample_args());
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  // The same pattern in a regress manifest.
  json manifest = {{"entries", {{{"name", "x"}, {"video", "frames/%s.png"},
                                 {"calib", kData + "/sample/calib.yml"},
                                 {"scene", kData + "/sample/scene.json"}}}}};
  std::ofstream(dir / "manifest.json") << manifest.dump();
  const CliRun reg = run_in(dir, "regress --manifest manifest.json --out-dir rout");
  EXPECT_EQ(reg.exit_code, 2) << reg.output;
}

// --- 2. Frames of another size ------------------------------------------------------------------

TEST(Reliability, FramesOfAnotherSizeAreSkippedInEveryOutput) {
  const fs::path dir = fresh_dir("rel_size");
  write_sample_frames(dir, 4, [](int i, cv::Mat& frame) {
    if (i == 1) cv::resize(frame, frame, {1280, 960});
    if (i == 2) cv::resize(frame, frame, {320, 240});
    return true;
  });
  const CliRun r = run_in(dir, "overlay --no-progress --video frames" + sample_args());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0001.png: frame is 1280x960, not the calibration's 640x480"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("0002.png: frame is 320x240"), std::string::npos) << r.output;
  EXPECT_EQ(count_frames((dir / "out/overlay.mp4").string()), 2);
  const auto rows = read_csv(dir / "out/poses.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[1][0], "0");
  EXPECT_EQ(rows[2][0], "3");
  const json timing = json::parse(read_all(dir / "out/timing.json"));
  EXPECT_EQ(timing["summary"]["frames"], 2);
  EXPECT_EQ(timing["summary"]["wrong_size_frames"], 2);
  EXPECT_EQ(timing["corrupt_frames"], json::array({1, 2}));
}

// --- 3. Exceptions are bad input, not aborts ----------------------------------------------------

TEST(Reliability, MalformedValuesAreExitTwoNeverAnAbort) {
  const fs::path dir = fresh_dir("rel_exceptions");
  const CliRun solve = solve_text(dir, R"({"camera":{"fx":1e400,"fy":760},"problems":[]})");
  EXPECT_EQ(solve.exit_code, 2) << solve.output;
  EXPECT_NE(solve.output.find("in.json: not valid JSON"), std::string::npos) << solve.output;
  const std::string base = R"({"targets": [{"name": "t", "type": "tag", "id": 0, "size": 0.05)";
  for (const std::string tail : {R"(, "family": 5}]})", R"(, "family": null}]})",
                                 R"(, "x": 1e400}]})"}) {
    std::ofstream(dir / "scene.json") << base + tail;
    const CliRun r = run_in(dir, "overlay --no-progress --scene scene.json" + sample_video_calib() + " --out o/o.mp4");
    EXPECT_EQ(r.exit_code, 2) << tail << ": " << r.output;
    EXPECT_NE(r.output.find("scene.json"), std::string::npos) << r.output;
  }
  std::ofstream(dir / "manifest.json") << R"({"entries": [], "policy": {"min_psnr_db": 1e400}})";
  EXPECT_EQ(run_in(dir, "regress --manifest manifest.json --out-dir rout").exit_code, 2);
  // A golden CSV with a cell that is not a number: that file and line are named.
  fs::copy_file(kData + "/golden/sample_000.png", dir / "sample_000.png");
  std::ofstream(dir / "sample_000.csv") << "target,status,rx,ry,rz,tx,ty,tz\n"
                                           "board,ok,abc,0,0,0,0,1\n";
  write_sample_000_manifest(dir);
  const CliRun golden = run_in(dir, "regress --manifest manifest.json --out-dir rout");
  EXPECT_EQ(golden.exit_code, 1) << golden.output;
  EXPECT_NE(golden.output.find("sample_000.csv:2: 'abc' is not a number"), std::string::npos)
      << golden.output;
}

// --- 4. Bounded work ----------------------------------------------------------------------------

TEST(Reliability, OversizedProblemsAndOptionsAreRefusedQuickly) {
  const fs::path dir = fresh_dir("rel_bounds");
  auto random_lines = [](int n) {
    json lines = json::array(), image = json::array();
    for (int i = 0; i < n; ++i) {
      lines.push_back({i % 7 * 0.1, i % 5 * 0.1, 1.0 + i % 3, i % 11 * 0.1, 0.3, 1.5});
      image.push_back({(i * 37) % 640, (i * 91) % 480, (i * 53) % 640, (i * 17) % 480});
    }
    return std::pair{lines, image};
  };
  const auto start = std::chrono::steady_clock::now();
  {
    auto [lines, image] = random_lines(1000);
    json doc = {{"camera", {{"fx", 700}, {"fy", 700}}},
                {"problems", {{{"object_lines", lines}, {"image_lines", image}}}}};
    const CliRun r = solve_text(dir, doc.dump());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json out = json::parse(r.output);
    EXPECT_EQ(out["results"][0]["status"], "invalid_input");
    EXPECT_NE(out["results"][0]["error"].get<std::string>().find("at most 200 lines"),
              std::string::npos);
  }
  {
    // Lines that no pose explains are not "ok".
    auto [lines, image] = random_lines(30);
    json doc = {{"camera", {{"fx", 700}, {"fy", 700}}},
                {"problems", {{{"object_lines", lines}, {"image_lines", image}}}}};
    const json out = json::parse(solve_text(dir, doc.dump()).output);
    EXPECT_NE(out["results"][0]["status"], "ok") << out.dump();
  }
  {
    json object = json::array(), image = json::array();
    for (int i = 0; i < 1000; ++i) {
      object.push_back({i * 0.001, (i * 7 % 13) * 0.01, (i * 3 % 17) * 0.01});
      image.push_back({i % 640, (i * 7) % 480});
    }
    json doc = {{"camera", {{"fx", 700}, {"fy", 700}}},
                {"problems", {{{"match", true}, {"object_points", object}, {"image_points", image}}}}};
    const json out = json::parse(solve_text(dir, doc.dump()).output);
    EXPECT_EQ(out["results"][0]["status"], "invalid_input") << out.dump();
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(20));
  for (const std::string option :
       {"--quad-decimate 1e30", "--quad-sigma 1e30", "--decode-sharpening 1e9",
        "--family tagStandard52h13 --max-hamming 2", "--detector-threads 1000"}) {
    const auto t0 = std::chrono::steady_clock::now();
    const CliRun r = run_in(dir, "overlay --no-progress " + option + " --out o/o.mp4");
    EXPECT_EQ(r.exit_code, 2) << option << ": " << r.output;
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10)) << option;
  }
  EXPECT_FALSE(fs::exists(dir / "o")) << "no output folder for a rejected option";
}

// --- 5. Write errors (a 1 MiB tmpfs: a full disk) ------------------------------------------------

class SmallDisk : public ::testing::Test {
 protected:
  void SetUp() override {
    // ctest runs the two tests of this fixture at once: a folder (and a mount) each.
    dir_ = fresh_dir(std::string("rel_disk_") +
                     ::testing::UnitTest::GetInstance()->current_test_info()->name());
    mount_ = dir_ / "disk";
    fs::create_directories(mount_);
    if (::mount("tmpfs", mount_.c_str(), "tmpfs", 0, "size=1m") != 0)
      GTEST_SKIP() << "cannot mount a small tmpfs here (needs root): " << std::strerror(errno);
    mounted_ = true;
  }
  void TearDown() override {
    if (mounted_) ::umount2(mount_.c_str(), MNT_DETACH);
  }
  fs::path dir_, mount_;
  bool mounted_ = false;
};

TEST_F(SmallDisk, AFullDiskIsAFailureAndKeepsTheEarlierOutputs) {
  // An earlier, good run's outputs, small enough to fit.
  const CliRun good = run_in(dir_, "overlay --no-progress --frames 0:2 --codec MJPG --out "
                                   "disk/o.avi --poses disk/p.csv --timing disk/t.json");
  ASSERT_EQ(good.exit_code, 0) << good.output;
  const std::string poses_before = read_all(mount_ / "p.csv");
  // The whole sample does not fit in 1 MiB.
  const CliRun r = run_in(dir_, "overlay --no-progress --codec MJPG --out disk/o.avi --poses "
                                "disk/p.csv --timing disk/t.json");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("disk full"), std::string::npos) << r.output;
  EXPECT_EQ(read_all(mount_ / "p.csv"), poses_before);
  EXPECT_EQ(count_frames((mount_ / "o.avi").string()), 2);
  EXPECT_TRUE(leftovers(mount_).empty());
}

TEST_F(SmallDisk, RegressUpdateOnAReadOnlyFolderFails) {
  fs::copy_file(kData + "/golden/sample_000.png", mount_ / "sample_000.png");
  fs::copy_file(kData + "/golden/sample_000.csv", mount_ / "sample_000.csv");
  write_sample_000_manifest(mount_);
  ASSERT_EQ(::mount(nullptr, mount_.c_str(), nullptr, MS_REMOUNT | MS_RDONLY, nullptr), 0)
      << std::strerror(errno);
  const CliRun r = run_in(dir_, "regress --update --manifest disk/manifest.json --out-dir rout");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(r.output.find("updated"), std::string::npos) << r.output;
}

// --- 6. Outputs never replace inputs or each other -----------------------------------------------

TEST(Reliability, TwoPathsNamingTheSameFileAreRefusedBeforeWriting) {
  const fs::path dir = fresh_dir("rel_same");
  fs::copy_file(kData + "/sample/sample.mp4", dir / "in.mp4");
  const std::string before = read_all(dir / "in.mp4");
  const std::string in = " --video in.mp4" + sample_args();
  for (const std::string outs :
       {" --out in.mp4", " --poses in.mp4", " --out ./x/../in.mp4",
        " --out o/a.mp4 --poses o/a.mp4", " --out o/a.mp4 --poses o/p.csv --timing o/p.csv",
        " --tum in.mp4"}) {
    const CliRun r = run_in(dir, "overlay --no-progress" + in + outs);
    EXPECT_EQ(r.exit_code, 2) << outs << ": " << r.output;
    EXPECT_NE(r.output.find("name the same file"), std::string::npos) << r.output;
  }
  EXPECT_EQ(read_all(dir / "in.mp4"), before);
  EXPECT_FALSE(fs::exists(dir / "o"));
}

// --- 7. Signals and concurrent runs --------------------------------------------------------------

TEST(Reliability, ASignalStopsTheRunCleanlyAndKeepsTheEarlierOutputs) {
  const fs::path dir = fresh_dir("rel_signal");
  for (const auto& [sig, code] : {std::pair{SIGINT, 130}, {SIGTERM, 143}}) {
    fs::create_directories(dir / "out");
    std::ofstream(dir / "out/poses.csv") << "earlier\n";
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::chdir(dir.c_str());
      std::freopen("log.txt", "w", stderr);
      execl(ARTRACK_EXECUTABLE, "artrack", "overlay", "--no-progress", "--sequential",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    // Signal once the run has begun writing (its staged output exists: the handler is in place
    // by then), not after a fixed delay: a sanitized build starts too slowly for one.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (leftovers(dir / "out").empty() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ::kill(pid, sig);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status)) << "killed by the signal instead of stopping";
    EXPECT_EQ(WEXITSTATUS(status), code);
    const std::string log = read_all(dir / "log.txt");
    EXPECT_NE(log.find("stopped by"), std::string::npos) << log;
    EXPECT_EQ(read_all(dir / "out/poses.csv"), "earlier\n");
    EXPECT_FALSE(fs::exists(dir / "out/overlay.mp4"));
    EXPECT_TRUE(leftovers(dir).empty());
  }
}

TEST(Reliability, ConcurrentRunsIntoOneFolderLeaveOneCompleteSet) {
  const fs::path dir = fresh_dir("rel_concurrent");
  // Two runs of different lengths at once: whichever finishes last, its three files agree.
  const std::string cmd = std::string(ARTRACK_EXECUTABLE) + " overlay --no-progress --frames ";
  const CliRun both = artrack::testing::run_shell(
      "cd '" + dir.string() + "' && (" + cmd + "0:60 & " + cmd + "0:90 & wait) 2>&1");
  const auto rows = read_csv(dir / "out/poses.csv");
  const json timing = json::parse(read_all(dir / "out/timing.json"));
  const long frames = timing["summary"]["frames"];
  EXPECT_TRUE(frames == 60 || frames == 90) << both.output;
  EXPECT_EQ(static_cast<long>(rows.size()) - 1, frames);
  EXPECT_EQ(count_frames((dir / "out/overlay.mp4").string()), frames);
  EXPECT_TRUE(leftovers(dir).empty());
}

// --- 8. Temporaries are never followed; non-regular outputs are never replaced -------------------

TEST(Reliability, PlantedSymlinksAndDeviceLikeOutputsAreNotFollowedOrReplaced) {
  const fs::path dir = fresh_dir("rel_symlink");
  fs::create_directories(dir / "out");
  std::ofstream(dir / "victim.txt") << "precious\n";
  // The temporary names of earlier versions, planted.
  for (const char* name : {"out/poses.partial.csv", "out/overlay.partial.mp4",
                           "out/timing.partial.json"})
    fs::create_symlink(dir / "victim.txt", dir / name);
  const CliRun r = run_in(dir, "overlay --no-progress --frames 0:5");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(read_all(dir / "victim.txt"), "precious\n");
  // An output that exists and is not a regular file: a FIFO (as /dev/null would be).
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0644), 0);
  const CliRun fifo = run_in(dir, "overlay --no-progress --frames 0:5 --timing fifo");
  EXPECT_EQ(fifo.exit_code, 2) << fifo.output;
  EXPECT_NE(fifo.output.find("not a regular file"), std::string::npos) << fifo.output;
  struct stat st {};
  ASSERT_EQ(::lstat((dir / "fifo").c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  fs::create_symlink(dir / "victim.txt", dir / "link.csv");
  EXPECT_EQ(run_in(dir, "overlay --no-progress --frames 0:5 --poses link.csv").exit_code, 2);
  EXPECT_EQ(read_all(dir / "victim.txt"), "precious\n");
}

// --- 9. regress stays in its folders -------------------------------------------------------------

TEST(Reliability, RegressEntryNamesCannotEscapeTheirFolders) {
  const fs::path dir = fresh_dir("rel_escape");
  const fs::path outside = fs::path(::testing::TempDir()) / "artrack_rel_escaped";
  fs::remove_all(outside);
  json entry = {{"name", "../../../../" + outside.string().substr(1) + "/x"},
                {"video", kData + "/sample/sample.mp4"},
                {"calib", kData + "/sample/calib.yml"},
                {"scene", kData + "/sample/scene.json"}};
  std::ofstream(dir / "manifest.json") << json{{"entries", {entry}}}.dump();
  for (const std::string mode : {"", " --update"}) {
    const CliRun r = run_in(dir, "regress --manifest manifest.json --out-dir rout" + mode);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("entries[0].name: must be a plain name"), std::string::npos);
  }
  // A golden path that leaves the manifest's folder (dir/m) for dir.
  entry["name"] = "ok_name";
  entry["expected_image"] = "../elsewhere.png";
  fs::create_directories(dir / "m");
  std::ofstream(dir / "m/manifest.json") << json{{"entries", {entry}}}.dump();
  const CliRun r = run_in(dir, "regress --update --manifest m/manifest.json --out-dir rout");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("expected_image: must be a path inside the manifest's folder"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(outside));
  EXPECT_FALSE(fs::exists(dir / "elsewhere.png"));
}

// --- 10. Messages blame the right thing ----------------------------------------------------------

TEST(Reliability, MessagesNameTheRealCulprit) {
  const fs::path dir = fresh_dir("rel_messages");
  const std::string calib = read_all(kData + "/sample/calib.yml");
  auto with_distortion = [&](const std::string& coefficients) {
    std::string c = calib;
    const auto at = c.find("distortion_coefficients");
    c = c.substr(0, at) + "distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n" +
        "   dt: d\n   data: [ " + coefficients + " ]\n";
    std::ofstream(dir / "c.yml") << c;
    return run_in(dir, "overlay --no-progress --calib c.yml --video " + kData +
                           "/sample/sample.mp4 --scene " + kData + "/sample/scene.json --out o/o.mp4");
  };
  for (const std::string bad : {".nan, 0., 0., 0., 0.", "-5., 0., 0., 0., 0."}) {
    const CliRun r = with_distortion(bad);
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find("c.yml: distortion_coefficients:"), std::string::npos) << r.output;
  }
  // A texture that is not an image: bad input (the scene and the field), before rendering.
  std::ofstream(dir / "bad.png") << "not a png";
  auto scene = json::parse(read_all(kData + "/sample/scene.json"));
  scene["objects"][0]["texture"] = "bad.png";
  std::ofstream(dir / "scene.json") << scene.dump();
  const CliRun tex = run_in(dir, "overlay --no-progress --scene scene.json" + sample_video_calib() + " --out o/o.mp4");
  EXPECT_EQ(tex.exit_code, 2) << tex.output;
  EXPECT_NE(tex.output.find("objects[0].texture: cannot decode"), std::string::npos) << tex.output;
  // An --out that cannot be created is said so, not blamed on the codec.
  std::ofstream(dir / "plain_file") << "x";
  const CliRun out = run_in(dir, "overlay --no-progress --out plain_file/o.mp4");
  EXPECT_EQ(out.exit_code, 2) << out.output;
  EXPECT_NE(out.output.find("--out"), std::string::npos) << out.output;
  EXPECT_EQ(out.output.find("codec"), std::string::npos) << out.output;
  // A focal length that makes every point infinite is the camera's fault, and says so.
  const CliRun fx = solve_text(dir, R"({"camera":{"fx":1e-320,"fy":700},"problems":[]})");
  EXPECT_EQ(fx.exit_code, 2);
  EXPECT_NE(fx.output.find("camera.fx"), std::string::npos) << fx.output;
  // A rejected option creates no folder.
  EXPECT_EQ(run_in(dir, "overlay --no-progress --codec xx --out new/o.mp4").exit_code, 2);
  EXPECT_EQ(run_in(dir, "overlay --no-progress --gl-backend vulkan --out new/o.mp4").exit_code, 2);
  EXPECT_FALSE(fs::exists(dir / "new"));
  EXPECT_FALSE(fs::exists(dir / "o"));
}

// What the calibration fuzzer found (tests/fuzz/corpus/calibration/found_*): OpenCV's parser
// allocated 48 GB for "rows: s", threw std::length_error through us on NUL bytes, and never
// returned on found_parser_hang.yml (11 minutes before it was stopped). Each is now refused
// at once: the whole run, process start included, within kQuickRefusalS.
TEST(Reliability, CalibrationFilesTheFuzzerFoundAreBadInput) {
  constexpr double kQuickRefusalS = 10;  // generous for a loaded 2-core machine; it takes ~0.05 s
  const fs::path dir = fresh_dir("rel_calib_fuzz");
  const std::string corpus = std::string(ARTRACK_SOURCE_DIR) + "/tests/fuzz/corpus/calibration/";
  for (const std::string name :
       {"found_rows_not_a_number.yml", "found_nul_bytes.yml", "found_parser_hang.yml"}) {
    const auto start = std::chrono::steady_clock::now();
    const CliRun r = run_in(dir, "overlay --no-progress --calib " + corpus + name + " --video " +
                                     kData + "/sample/sample.mp4 --scene " + kData +
                                     "/sample/scene.json --out o/o.mp4");
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.output;
    EXPECT_NE(r.output.find(name), std::string::npos) << r.output;
    EXPECT_LT(seconds, kQuickRefusalS) << name;
    EXPECT_FALSE(fs::exists(dir / "o")) << name;
  }
}

// --- 11. Values out of range are refused, not accepted silently ----------------------------------

TEST(Reliability, OutOfRangeValuesAreRefused) {
  const fs::path dir = fresh_dir("rel_ranges");
  auto scene_run = [&](const std::string& target) {
    std::ofstream(dir / "scene.json") << R"({"targets": [)" + target + "]}";
    return run_in(dir, "overlay --no-progress --scene scene.json" + sample_video_calib() + " --out o/o.mp4");
  };
  for (const std::string id : {"587", "1e9", "-1"}) {
    const CliRun r = scene_run(R"({"name": "t", "type": "tag", "id": )" + id + R"(, "size": 0.05})");
    EXPECT_EQ(r.exit_code, 2) << id << ": " << r.output;
    EXPECT_NE(r.output.find("targets[0].id"), std::string::npos) << r.output;
  }
  const std::string cube = R"({"name": "c", "type": "corner_object", "points": [[0,0,0],[1,0,0],
      [0,1,0],[0,0,1]], "faces": [[0,1,2]], "initial_pose": )";
  for (const std::string pose : {"5", R"({"position": [0,0,1], "rotaton": [0,0,0]})",
                                 R"({"position": [0,0,1]}, "acquire": 1)",
                                 R"({"position": [0,0,1]}, "relocalize": "yes")"}) {
    const CliRun r = scene_run(cube + pose + "}");
    EXPECT_EQ(r.exit_code, 2) << pose << ": " << r.output;
    const char* field = pose.find("acquire") != std::string::npos      ? "targets[0].acquire"
                        : pose.find("relocalize") != std::string::npos ? "targets[0].relocalize"
                                                                        : "initial_pose";
    EXPECT_NE(r.output.find(field), std::string::npos) << r.output;
  }
  {
    // Without an initial pose the object is searched for; with the search off too, there is
    // nothing to start from.
    const std::string no_start = R"({"name": "c", "type": "corner_object", "points": [[0,0,0],
        [1,0,0], [0,1,0], [0,0,1]], "faces": [[0,1,2]], "acquire": false})";
    const CliRun r = scene_run(no_start);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("targets[0].initial_pose"), std::string::npos) << r.output;
  }
  std::ofstream(dir / "scene.json")
      << R"({"targets": [{"name": "t", "type": "tag", "id": 0, "size": 0.05}],
             "objects": [{"type": "box", "target": "t", "size": [1e30, 1, 1]}]})";
  EXPECT_EQ(run_in(dir, "overlay --no-progress --scene scene.json" + sample_video_calib() + " --out o/o.mp4").exit_code, 2);
  for (const std::string frames : {"0x10:", "5x:10", "1:2:3", "-1:", ":0"}) {
    const CliRun r = run_in(dir, "overlay --no-progress --frames " + frames + " --out o/o.mp4");
    EXPECT_EQ(r.exit_code, 2) << frames << ": " << r.output;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const CliRun past = run_in(dir, "overlay --no-progress --frames 100000: --out o/o.mp4");
  EXPECT_EQ(past.exit_code, 2) << past.output;
  EXPECT_NE(past.output.find("past the end"), std::string::npos) << past.output;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  EXPECT_EQ(run_in(dir, "synth --seconds -1 --out-dir s").exit_code, 2);
  EXPECT_FALSE(fs::exists(dir / "s"));
}

// --- 12. regress compares something, and says what it wrote --------------------------------------

TEST(Reliability, RegressRefusesAnEmptyGoldenFileAndReportsOnlyWhatItWrote) {
  const fs::path dir = fresh_dir("rel_regress");
  fs::copy_file(kData + "/golden/sample_000.png", dir / "sample_000.png");
  std::ofstream(dir / "sample_000.csv") << "target,status,rx,ry,rz,tx,ty,tz\n";
  write_sample_000_manifest(dir);
  const CliRun r = run_in(dir, "regress --manifest manifest.json --out-dir rout");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("holds no target row"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("diff images in"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "rout/sample_000_diff.png"));
}

// --- 13. Inputs the second hostile probe tried -----------------------------------------------

// A command that may block for ever, ended by SIGKILL after `seconds` (exit 137 then).
CliRun run_bounded(const fs::path& dir, int seconds, const std::string& args) {
  return artrack::testing::run_shell("cd '" + dir.string() + "' && timeout -s KILL " +
                                     std::to_string(seconds) + " " + ARTRACK_EXECUTABLE + " " +
                                     args + " 2>&1");
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The sample's scene with a corner_object target whose model is `model` (in `dir`), and its
// first object's texture `texture` (in `dir`).
void write_scene_with_files(const fs::path& dir, const std::string& model,
                            const std::string& texture) {
  auto scene = json::parse(read_all(kData + "/sample/scene.json"));
  scene["targets"].push_back({{"name", "obj"}, {"type", "corner_object"}, {"model", model}});
  scene["objects"][0]["texture"] = texture;
  scene["objects"][2]["texture"] = texture;
  std::ofstream(dir / "scene.json") << scene.dump();
}

const std::string kBoxCao =
    "V1\n8\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n0\n0\n6\n"
    "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 0 4 7 3\n0\n0\n";

TEST(Reliability, OutputsNeverReplaceAFileTheSceneReads) {
  const fs::path dir = fresh_dir("rel_scene_inputs");
  std::ofstream(dir / "sub.cao") << kBoxCao;
  std::ofstream(dir / "m.cao") << "load(\"sub.cao\")\n";
  fs::copy_file(kData + "/sample/texture.png", dir / "texture.png");
  fs::create_hard_link(dir / "sub.cao", dir / "linked.csv");
  write_scene_with_files(dir, "m.cao", "texture.png");
  const std::string model = read_all(dir / "m.cao"), sub = read_all(dir / "sub.cao"),
                    texture = read_all(dir / "texture.png");
  for (const std::string outs : {" --poses m.cao", " --poses sub.cao", " --timing texture.png",
                                 " --out ./texture.png", " --poses linked.csv",
                                 " --tum sub.cao"}) {
    const CliRun r = run_in(dir, "overlay --no-progress --frames 0:2 --scene scene.json" + sample_video_calib() + outs);
    EXPECT_EQ(r.exit_code, 2) << outs << ": " << r.output;
    EXPECT_NE(r.output.find("name the same file"), std::string::npos) << outs << ": " << r.output;
  }
  EXPECT_EQ(read_all(dir / "m.cao"), model);
  EXPECT_EQ(read_all(dir / "sub.cao"), sub);
  EXPECT_EQ(read_all(dir / "texture.png"), texture);
  EXPECT_FALSE(fs::exists(dir / "out"));
  EXPECT_TRUE(leftovers(dir).empty());
}

TEST(Reliability, FifosAmongTheInputsAreRefusedNotWaitedOn) {
  const fs::path dir = fresh_dir("rel_fifo_inputs");
  write_sample_frames(dir, 4, [](int, cv::Mat&) { return true; });
  fs::remove(dir / "frames/0002.png");
  ASSERT_EQ(::mkfifo((dir / "frames/0002.png").c_str(), 0644), 0);
  ASSERT_EQ(::mkfifo((dir / "fifo.json").c_str(), 0644), 0);
  ASSERT_EQ(::mkfifo((dir / "fifo.mp4").c_str(), 0644), 0);
  ASSERT_EQ(::mkfifo((dir / "fifo.cao").c_str(), 0644), 0);
  ASSERT_EQ(::mkfifo((dir / "fifo.png").c_str(), 0644), 0);
  struct Case {
    std::string args, named;
  };
  write_scene_with_files(dir, "fifo.cao", kData + "/sample/texture.png");
  std::ofstream(dir / "scene_fifo_model.json") << read_all(dir / "scene.json");
  write_scene_with_files(dir, "m.cao", "fifo.png");
  std::ofstream(dir / "m.cao") << kBoxCao;
  std::ofstream(dir / "scene_fifo_texture.json") << read_all(dir / "scene.json");
  for (const Case& c : std::vector<Case>{
           {"--video 'frames/%04d.png'", "frames/0002.png"},
           {"--scene fifo.json", "fifo.json"},
           {"--video fifo.mp4", "fifo.mp4"},
           {"--scene scene_fifo_model.json", "fifo.cao"},
           {"--scene scene_fifo_texture.json", "fifo.png"}}) {
    const auto start = std::chrono::steady_clock::now();
    const std::string rest = c.args.rfind("--video", 0) == 0 ? sample_args() : sample_video_calib();
    const CliRun r = run_bounded(dir, 20, "overlay --no-progress --out o/o.mp4 " + c.args + rest);
    EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.output;
    EXPECT_NE(r.output.find(c.named), std::string::npos) << c.args << ": " << r.output;
    EXPECT_NE(r.output.find("regular file"), std::string::npos) << c.args << ": " << r.output;
    EXPECT_LT(seconds_since(start), 10) << c.args;
  }
  EXPECT_FALSE(fs::exists(dir / "o"));
  // `solve --input` takes a regular file or '-', and no more than 256 MB of either.
  EXPECT_EQ(run_bounded(dir, 20, "solve --input /dev/zero").exit_code, 2);
  const CliRun fifo = run_bounded(dir, 20, "solve --input fifo.json");
  EXPECT_EQ(fifo.exit_code, 2) << fifo.output;
  EXPECT_NE(fifo.output.find("fifo.json: not a regular file"), std::string::npos) << fifo.output;
  {
    std::ofstream big(dir / "big.json");
    big.close();
    fs::resize_file(dir / "big.json", (std::uintmax_t{256} << 20) + 1);  // sparse: no disk used
  }
  const CliRun big = run_bounded(dir, 20, "solve --input big.json");
  EXPECT_EQ(big.exit_code, 2) << big.output;
  EXPECT_NE(big.output.find("larger than 256 MB"), std::string::npos) << big.output;
  fs::remove(dir / "big.json");
  const auto t0 = std::chrono::steady_clock::now();
  const CliRun piped = artrack::testing::run_shell(
      "cd '" + dir.string() + "' && head -c 300000000 /dev/zero | timeout -s KILL 60 " +
      ARTRACK_EXECUTABLE + " solve 2>&1");
  EXPECT_EQ(piped.exit_code, 2) << piped.output.substr(0, 500);
  EXPECT_NE(piped.output.find("larger than 256 MB"), std::string::npos);
  EXPECT_LT(seconds_since(t0), 30);
}

// A CRC-32 (PNG's chunk checksum), so that a forged header is one a decoder would accept.
uint32_t crc32(const std::string& bytes) {
  uint32_t c = 0xffffffffu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}

// A valid 1x1 PNG whose header is rewritten to declare `side` x `side` pixels.
std::string png_declaring(uint32_t side) {
  std::vector<uchar> png;
  cv::imencode(".png", cv::Mat(1, 1, CV_8UC3, cv::Scalar(0, 0, 255)), png);
  std::string b(png.begin(), png.end());
  for (int k = 0; k < 4; ++k) {
    b[16 + k] = static_cast<char>((side >> (24 - 8 * k)) & 0xff);
    b[20 + k] = static_cast<char>((side >> (24 - 8 * k)) & 0xff);
  }
  const uint32_t crc = crc32(b.substr(12, 17));  // "IHDR" and its 13 bytes
  for (int k = 0; k < 4; ++k) b[29 + k] = static_cast<char>((crc >> (24 - 8 * k)) & 0xff);
  return b;
}

TEST(Reliability, ImagesAreMeasuredByTheirHeaderBeforeDecoding) {
  const fs::path dir = fresh_dir("rel_image_bomb");
  std::ofstream(dir / "bomb.png", std::ios::binary) << png_declaring(60000);
  std::ofstream(dir / "big.png", std::ios::binary) << png_declaring(8193);
  std::ofstream(dir / "m.cao") << kBoxCao;
  for (const std::string texture : {"bomb.png", "big.png"}) {
    write_scene_with_files(dir, "m.cao", texture);
    const auto start = std::chrono::steady_clock::now();
    const CliRun r = run_in(dir, "overlay --no-progress --scene scene.json" + sample_video_calib() + " --out o/o.mp4");
    EXPECT_EQ(r.exit_code, 2) << texture << ": " << r.output;
    EXPECT_NE(r.output.find("objects[0].texture"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("more than 8192 a side"), std::string::npos) << r.output;
    EXPECT_LT(seconds_since(start), 10);
  }
  EXPECT_FALSE(fs::exists(dir / "o"));
  // A frame of a sequence declaring 60000x60000: skipped as undecodable, never decoded.
  write_sample_frames(dir, 3, [](int, cv::Mat&) { return true; });
  std::ofstream(dir / "frames/0001.png", std::ios::binary | std::ios::trunc) << png_declaring(60000);
  const CliRun seq = run_in(dir, "overlay --no-progress --video frames" + sample_args());
  EXPECT_EQ(seq.exit_code, 0) << seq.output;
  const json timing = json::parse(read_all(dir / "out/timing.json"));
  EXPECT_EQ(timing["summary"]["frames"], 2);
}

TEST(Reliability, TargetNamesThatWouldBreakTheCsvAreRefused) {
  const fs::path dir = fresh_dir("rel_names");
  for (const std::string& name :
       std::vector<std::string>{"a,b", "a\nc", "c\"d", std::string("x\0y", 3), "x\u202ey"}) {
    json scene = {{"targets", {{{"name", name}, {"type", "tag"}, {"id", 0}, {"size", 0.05}}}}};
    std::ofstream(dir / "scene.json") << scene.dump();
    const CliRun r = run_in(dir, "overlay --no-progress --scene scene.json" + sample_video_calib() + " --out o/o.mp4");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("scene.json: targets[0].name: must not contain"), std::string::npos)
        << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "o"));
}

// Spot models the correspondence search cannot work with are refused at load, naming the field:
// points on one line, two points alike, more than the search takes, a `facing` in the plate's
// plane or on points that are not flat.
TEST(Reliability, SpotModelsThatCannotBePosedAreRefusedAtLoad) {
  const fs::path dir = fresh_dir("rel_spots");
  const json plate = {{0, 0, 0}, {0.1, 0, 0}, {0.1, 0.08, 0}, {0, 0.08, 0}, {0.03, 0.02, 0}};
  json many = json::array();
  for (int i = 0; i < 130; ++i) many.push_back({0.01 * (i % 10), 0.01 * (i / 10), 0});
  struct Case {
    json points, facing;
    std::string field, says;
  };
  const std::vector<Case> cases = {
      {{{0, 0, 0}, {0.1, 0, 0}, {0.2, 0, 0}, {0.3, 0, 0}}, nullptr, "targets[0].points",
       "all on one line"},
      {{{0, 0, 0}, {0.1, 0, 0}, {0.1, 0.08, 0}, {0.1, 0, 0}}, nullptr, "targets[0].points[3]",
       "the same point as points[1]"},
      {many, nullptr, "targets[0].points", "more than 128 spots"},
      {plate, {1, 0, 0}, "targets[0].facing", "must point out of the points' plane"},
      {{{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}}, {0, 0, 1}, "targets[0].facing",
       "coplanar points"}};
  for (const Case& c : cases) {
    json target = {{"name", "dots"}, {"type", "corner_object"}, {"detector", "bright_blobs"},
                   {"points", c.points}};
    if (!c.facing.is_null()) target["facing"] = c.facing;
    std::ofstream(dir / "scene.json") << json{{"targets", {target}}}.dump();
    const CliRun r = run_in(dir, "overlay --no-progress --scene scene.json" + sample_video_calib() + " --out o/o.mp4");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("scene.json: " + c.field + ": "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(c.says), std::string::npos) << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "o"));
}

TEST(Reliability, TemporariesOfAKilledRunAreRemovedByTheNextRun) {
  const fs::path dir = fresh_dir("rel_stale");
  fs::create_directories(dir / "out");
  const pid_t gone = fork();
  ASSERT_GE(gone, 0);
  if (gone == 0) _exit(0);
  ::waitpid(gone, nullptr, 0);  // its id now names no process
  const std::string dead = std::to_string(gone), alive = std::to_string(getpid());
  const std::vector<std::string> stale = {".overlay." + dead + "-0000beef.partial.mp4",
                                          ".poses." + dead + "-0123abcd.partial.csv",
                                          ".timing." + dead + "-89abcdef.partial.json"};
  for (const auto& name : stale) std::ofstream(dir / "out" / name) << "stale";
  // A run killed a moment ago whose parent has not yet collected it (a zombie) is gone too.
  const pid_t zombie = fork();
  ASSERT_GE(zombie, 0);
  if (zombie == 0) _exit(0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::string of_zombie = ".timing." + std::to_string(zombie) + "-0badf00d.partial.json";
  std::ofstream(dir / "out" / of_zombie) << "stale";
  const std::string live = ".poses." + alive + "-0000beef.partial.csv";
  std::ofstream(dir / "out" / live) << "a running process's";
  std::ofstream(dir / "out/.notes.partial.txt") << "not of our naming";
  const CliRun r = run_in(dir, "overlay --no-progress --frames 0:2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const auto& name : stale) EXPECT_FALSE(fs::exists(dir / "out" / name)) << name;
  EXPECT_FALSE(fs::exists(dir / "out" / of_zombie));
  ::waitpid(zombie, nullptr, 0);
  EXPECT_TRUE(fs::exists(dir / "out" / live));
  EXPECT_TRUE(fs::exists(dir / "out/.notes.partial.txt"));
}

TEST_F(SmallDisk, ADiskFullBeforeTheFirstFrameIsAFailureNotTheCodec) {
  {
    std::ofstream fill(mount_ / "fill", std::ios::binary);
    const std::string block(64 * 1024, 'x');
    while (fill.write(block.data(), static_cast<std::streamsize>(block.size()))) fill.flush();
  }
  const CliRun r = run_in(dir_, "overlay --no-progress --frames 0:2 --out disk/o.mp4 --poses "
                                "disk/p.csv --timing disk/t.json");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("no space left on disk"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("codec"), std::string::npos) << r.output;
  EXPECT_TRUE(leftovers(mount_).empty());
}

}  // namespace

// --- 14. Signals at every step, allocation failures, memory over a long run ---------------------

namespace proc {

// A field of /proc/PID/status ("VmPeak:", "SigCgt:") as its first number (kB for the Vm
// fields, a hex mask for SigCgt); -1 when the process or the field is gone.
long long status_field(pid_t pid, const std::string& field, int base = 10) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(field, 0) == 0) return std::stoll(line.substr(field.size()), nullptr, base);
  return -1;
}

// Whether `pid` catches SIGTERM yet (its handler is in place).
bool catches_sigterm(pid_t pid) {
  const long long mask = status_field(pid, "SigCgt:", 16);
  return mask > 0 && (mask >> (SIGTERM - 1)) & 1;
}

// `artrack ARGS` started in `dir`, its stderr (and stdout) into dir/log.txt; with
// `address_space_bytes` > 0 under that RLIMIT_AS.
pid_t start(const fs::path& dir, const std::vector<std::string>& args,
            rlim_t address_space_bytes = 0) {
  const pid_t pid = fork();
  if (pid != 0) return pid;
  if (::chdir(dir.c_str()) != 0) _exit(126);
  std::freopen("log.txt", "w", stderr);
  std::freopen("log.txt", "a", stdout);
  if (address_space_bytes > 0) {
    const rlimit cap{address_space_bytes, address_space_bytes};
    if (::setrlimit(RLIMIT_AS, &cap) != 0) _exit(125);
  }
  std::vector<char*> argv = {const_cast<char*>("artrack")};
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  execv(ARTRACK_EXECUTABLE, argv.data());
  _exit(127);
}

// Waits for `pid`, at most `limit_s` (then it is killed: a hang fails the test rather than
// holding it); its wait status.
int wait_for(pid_t pid, double limit_s = 120) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<long>(limit_s * 1000));
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      ADD_FAILURE() << "the process did not end within " << limit_s << " s: killed";
      return status;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return status;
}

}  // namespace proc

// What a signal leaves: nothing of the run's outputs (`outputs`, relative to `dir`: overlay's
// by default), no temporary, one line saying so.
void expect_stopped_cleanly(const fs::path& dir, int status, int sig, const std::string& when,
                            const std::vector<std::string>& outputs = {
                                "out/overlay.mp4", "out/poses.csv", "out/timing.json"}) {
  ASSERT_TRUE(WIFEXITED(status)) << when << ": ended by signal " << WTERMSIG(status)
                                 << " instead of stopping";
  EXPECT_EQ(WEXITSTATUS(status), 128 + sig) << when << ": " << read_all(dir / "log.txt");
  const std::string log = read_all(dir / "log.txt");
  EXPECT_NE(log.find(sig == SIGINT ? "stopped by SIGINT" : "stopped by SIGTERM"), std::string::npos)
      << when << ": " << log;
  for (const std::string& name : outputs)
    EXPECT_FALSE(fs::exists(dir / name)) << when << ": " << name;
  EXPECT_TRUE(leftovers(dir).empty()) << when;
}

// SIGINT and SIGTERM at each step of a run: as soon as the process catches them (before its
// options are parsed), while the scene's textures are checked, while the renderer loads them
// (the staged outputs exist), and in the frame loop. Each ends the run within kStopWithinS.
// Eight 4096x4096 textures take seconds to read twice; each one's decode is the longest step
// that cannot be interrupted (about 0.4 s of CPU here), so a run that checked its stop flag
// only between the loading steps (the scene's load is one) missed the bound.
TEST(Reliability, ASignalAtAnyStepEndsTheRunPromptlyWithNothingWritten) {
  constexpr double kStopWithinS = 2.0;
  constexpr int kTextures = 8;
  const fs::path dir = fresh_dir("rel_signal_steps");
  {
    cv::Mat texture(4096, 4096, CV_8UC3);
    for (int r = 0; r < texture.rows; ++r)
      for (int c = 0; c < texture.cols; ++c)
        texture.at<cv::Vec3b>(r, c) = {static_cast<uchar>(c), static_cast<uchar>(r), 128};
    ASSERT_TRUE(cv::imwrite((dir / "t0.png").string(), texture));
  }
  auto scene = json::parse(read_all(kData + "/sample/scene.json"));
  scene["objects"][0]["texture"] = "t0.png";
  scene["objects"][2]["texture"] = "t0.png";
  for (int k = 1; k < kTextures; ++k) {
    const std::string name = "t" + std::to_string(k) + ".png";
    fs::create_hard_link(dir / "t0.png", dir / name);  // another path: read again
    auto quad = scene["objects"][2];
    quad["texture"] = name;
    scene["objects"].push_back(quad);
  }
  std::ofstream(dir / "scene.json") << scene.dump();
  const std::vector<std::string> textured = {"overlay", "--no-progress", "--scene", "scene.json",
                                             "--video", kData + "/sample/sample.mp4",
                                             "--calib", kData + "/sample/calib.yml"};
  const std::vector<std::string> sample = {"overlay", "--no-progress"};
  struct Step {
    std::string name;
    std::vector<std::string> args;
    bool after_outputs;  // wait for the staged outputs, else for the handler only
    int delay_ms;        // then this long
  };
  const std::vector<Step> steps = {{"at start", textured, false, 0},
                                   {"checking the textures", textured, false, 600},
                                   {"loading the textures", textured, true, 100},
                                   {"in the frame loop", sample, true, 500}};
  for (const Step& step : steps)
    for (const int sig : {SIGINT, SIGTERM}) {
      const std::string when = step.name + ", " + (sig == SIGINT ? "SIGINT" : "SIGTERM");
      fs::remove_all(dir / "out");
      const pid_t pid = proc::start(dir, step.args);
      ASSERT_GT(pid, 0);
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      while (!proc::catches_sigterm(pid) && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      while (step.after_outputs && leftovers(dir / "out").empty() &&
             std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      std::this_thread::sleep_for(std::chrono::milliseconds(step.delay_ms));
      const auto sent = std::chrono::steady_clock::now();
      ::kill(pid, sig);
      const int status = proc::wait_for(pid);
      EXPECT_LT(seconds_since(sent), kStopWithinS) << when;
      expect_stopped_cleanly(dir, status, sig, when);
    }
}

// `synth` stages every output (the clip, the ground truth, calib, scene, texture, the
// --png-dir frames) beside its final name, like overlay. A signal mid-render stops it at the
// next frame within kStopWithinS: none of the outputs, no temporary. Before, it wrote under
// the final names and kept the default action: SIGTERM killed it with a partial clip and
// ground truth in place. A temporary of a dead run of the same naming, planted in its folder,
// is removed as overlay's are (the same StagedFile).
TEST(Reliability, ASignalStopsSynthMidRenderWithNoClipLeft) {
  constexpr double kStopWithinS = 2.0;
  const fs::path dir = fresh_dir("rel_signal_synth");
  const std::vector<std::string> outputs = {"clip/sample.mp4", "clip/ground_truth.csv",
                                            "clip/calib.yml", "clip/scene.json",
                                            "clip/texture.png", "frames/0000.png"};
  const pid_t gone = fork();
  ASSERT_GE(gone, 0);
  if (gone == 0) _exit(0);
  ::waitpid(gone, nullptr, 0);  // its id now names no process
  for (const int sig : {SIGINT, SIGTERM}) {
    const std::string when = sig == SIGINT ? "SIGINT" : "SIGTERM";
    fs::remove_all(dir / "clip");
    fs::remove_all(dir / "frames");
    fs::create_directories(dir / "clip");
    std::ofstream(dir / "clip" / (".sample." + std::to_string(gone) + "-0000beef.partial.mp4"))
        << "stale";
    // A minute of frames: minutes to render, so the signal always comes mid-render.
    const pid_t pid = proc::start(dir, {"synth", "--out-dir", "clip", "--seconds", "60",
                                        "--png-dir", "frames"});
    ASSERT_GT(pid, 0);
    // The clip's writer has started: its staged video exists (or, before, the clip itself).
    const auto started = [&] {
      for (const auto& path : leftovers(dir / "clip"))
        if (path.find("/.sample.") != std::string::npos &&
            path.find(std::to_string(gone)) == std::string::npos)
          return true;
      return fs::exists(dir / "clip/sample.mp4");
    };
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (!started() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::this_thread::sleep_for(std::chrono::milliseconds(400));  // a few frames in
    const auto sent = std::chrono::steady_clock::now();
    ::kill(pid, sig);
    const int status = proc::wait_for(pid);
    EXPECT_LT(seconds_since(sent), kStopWithinS) << when;
    expect_stopped_cleanly(dir, status, sig, when, outputs);
    EXPECT_FALSE(fs::exists(dir / "frames") && !fs::is_empty(dir / "frames")) << when;
  }
}

// `solve` checks the flag while it reads and parses its input and between problems, and writes
// its results only once every problem is solved: a signal at any of those steps is 130 / 143
// with one line and nothing on standard output. Before, it kept the default action (killed by
// the signal). Three moments: waiting on a standard input that never comes (the read returns at
// the signal), a document of many problems mid-run (parsing or solving), and early in the run.
TEST(Reliability, ASignalStopsSolveWithNothingWritten) {
  constexpr double kStopWithinS = 2.0;
  const fs::path dir = fresh_dir("rel_signal_solve");
  {
    // About 4 s of CPU here in Release (each problem a noisy cube: POSIT, then OI; 20000 took
    // 1.2 s), so that the signal 1 s in always comes mid-run.
    json problems = json::array();
    for (int i = 0; i < 60000; ++i) {
      const double d = 0.01 * (i % 97);
      problems.push_back(
          {{"object_points",
            {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0}, {0, 0, 10}, {10, 0, 10},
             {10, 10, 10}, {0, 10, 10}}},
           {"image_points",
            {{0 + d, 0}, {80, -93 + d}, {245, -77}, {185 - d, 32}, {32, 135}, {99, 35 + d},
             {247, 62}, {195, 179}}}});
    }
    std::ofstream(dir / "many.json")
        << json{{"camera", {{"fx", 760}, {"fy", 760}, {"cx", 0}, {"cy", 0}}},
                {"method", "posit+oi"},
                {"problems", problems}}
               .dump();
  }
  struct Moment {
    std::string name;
    std::vector<std::string> args;
    int delay_ms;  // after the handler is in place
  };
  const std::vector<Moment> moments = {{"waiting on standard input", {"solve", "--input", "-"}, 300},
                                       {"mid-run", {"solve", "--input", "many.json"}, 1000},
                                       {"early", {"solve", "--input", "many.json"}, 0}};
  for (const Moment& m : moments)
    for (const int sig : {SIGINT, SIGTERM}) {
      const std::string when = m.name + ", " + (sig == SIGINT ? "SIGINT" : "SIGTERM");
      // Standard input a pipe this test holds open and never writes to.
      int input[2];
      ASSERT_EQ(::pipe(input), 0);
      const pid_t pid = fork();
      ASSERT_GE(pid, 0);
      if (pid == 0) {
        ::dup2(input[0], STDIN_FILENO);
        ::close(input[0]);
        ::close(input[1]);
        if (::chdir(dir.c_str()) != 0) _exit(126);
        std::freopen("log.txt", "w", stderr);
        std::freopen("log.txt", "a", stdout);
        std::vector<char*> argv = {const_cast<char*>("artrack")};
        for (const auto& a : m.args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        execv(ARTRACK_EXECUTABLE, argv.data());
        _exit(127);
      }
      ::close(input[0]);
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      while (!proc::catches_sigterm(pid) && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      std::this_thread::sleep_for(std::chrono::milliseconds(m.delay_ms));
      const auto sent = std::chrono::steady_clock::now();
      ::kill(pid, sig);
      const int status = proc::wait_for(pid);
      ::close(input[1]);
      EXPECT_LT(seconds_since(sent), kStopWithinS) << when;
      expect_stopped_cleanly(dir, status, sig, when, {});
      EXPECT_EQ(read_all(dir / "log.txt").find("results"), std::string::npos) << when;
    }
}

// `regress` stages its golden files (--update), diff images and summary and renames them only
// when every entry is done: a signal between entries, or while one reads its way to its frame,
// is 130 / 143 with one line, no golden file replaced, no summary, no temporary. Before, it kept
// the default action, and --update had rewritten the golden files of the entries done so far.
TEST(Reliability, ASignalStopsRegressAndReplacesNoGoldenFile) {
  constexpr double kStopWithinS = 2.0;
  // Enough entries that the run is still going when the signal comes 1.5 s in: 8 took 1.3 s in
  // all on a quiet machine (about 0.16 s an entry), and the run had ended by then.
  constexpr int kEntries = 40;
  const fs::path dir = fresh_dir("rel_signal_regress");
  json entries = json::array();
  for (int k = 0; k < kEntries; ++k) {
    const std::string name = "e" + std::to_string(k);
    // Frame 250 of the sample: each entry decodes 250 frames before it renders.
    entries.push_back({{"name", name}, {"video", kData + "/sample/sample.mp4"},
                       {"calib", kData + "/sample/calib.yml"},
                       {"scene", kData + "/sample/scene.json"}, {"frame", 250}});
  }
  std::ofstream(dir / "manifest.json") << json{{"entries", entries}}.dump();
  for (const std::string mode : {"--update", "compare"})
    for (const int sig : {SIGINT, SIGTERM}) {
      const std::string when = mode + ", " + (sig == SIGINT ? "SIGINT" : "SIGTERM");
      // Golden files that differ from what the entries render: compared, each entry fails
      // and would write its diff images; updated, each would be replaced.
      for (int k = 0; k < kEntries; ++k) {
        fs::copy_file(kData + "/golden/sample_000.png", dir / ("e" + std::to_string(k) + ".png"),
                      fs::copy_options::overwrite_existing);
        fs::copy_file(kData + "/golden/sample_000.csv", dir / ("e" + std::to_string(k) + ".csv"),
                      fs::copy_options::overwrite_existing);
      }
      fs::remove_all(dir / "rout");
      std::vector<std::string> args = {"regress", "--manifest", "manifest.json", "--out-dir",
                                       "rout"};
      if (mode == "--update") args.push_back("--update");
      const pid_t pid = proc::start(dir, args);
      ASSERT_GT(pid, 0);
      // 1.5 s after its handler is in place: part-way through the entries (0.16 s each on a
      // quiet machine, a second or more under load), reading frames or rendering.
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      while (!proc::catches_sigterm(pid) && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      std::this_thread::sleep_for(std::chrono::milliseconds(1500));
      const auto sent = std::chrono::steady_clock::now();
      ::kill(pid, sig);
      const int status = proc::wait_for(pid);
      EXPECT_LT(seconds_since(sent), kStopWithinS) << when;
      std::vector<std::string> outputs = {"rout/summary.json"};
      for (int k = 0; k < kEntries; ++k) {
        outputs.push_back("rout/e" + std::to_string(k) + "_diff.png");
        outputs.push_back("rout/e" + std::to_string(k) + "_actual.png");
        EXPECT_EQ(read_all(dir / ("e" + std::to_string(k) + ".png")),
                  read_all(kData + "/golden/sample_000.png"))
            << when << ": e" << k << ".png replaced";
        EXPECT_EQ(read_all(dir / ("e" + std::to_string(k) + ".csv")),
                  read_all(kData + "/golden/sample_000.csv"))
            << when << ": e" << k << ".csv replaced";
      }
      expect_stopped_cleanly(dir, status, sig, when, outputs);
    }
}

using artrack::testing::kSanitized;  // a sanitizer's shadow memory does not fit under an address-space cap

// A legal texture (8192x8192, the largest taken) under an address-space cap it does not fit
// in: the run fails with exit 1 and one line naming the step and the shortage, never SIGABRT
// (an exception thrown again from a stage thread's handler, a std::thread left joinable when
// another could not start) or SIGSEGV (Mesa's context made with no memory left), and leaves
// no output. Two caps: just above what the process holds at start (the scene's check of the
// texture fails), and just above what a run with the sample's small texture peaks at (the
// renderer's copy of it fails).
TEST(Reliability, AnAllocationFailureIsExitOneNamingTheStepNeverAnAbort) {
  if (kSanitized) GTEST_SKIP() << "sanitizer shadow memory does not fit under RLIMIT_AS";
  // Below what the texture needs (201 MB decoded, 268 MB as RGBA, 268 MB in the GL), above
  // what a few frames of the sample and the growth of a run's bookkeeping need.
  constexpr long long kMarginBytes = 120ll << 20;
  // OpenBLAS's worker thread (OpenCV loads it) takes a 128 MB buffer as the process starts;
  // under a cap that leaves it less it retries for ever and the process hangs at exit
  // (REFERENCE.md, "Reliability"): the cap at start leaves it that much more.
  constexpr long long kBlasBufferBytes = 128ll << 20;
  const fs::path dir = fresh_dir("rel_memory_cap");
  {
    cv::Mat texture(8192, 8192, CV_8UC3);
    for (int r = 0; r < texture.rows; ++r)
      for (int c = 0; c < texture.cols; ++c)
        texture.at<cv::Vec3b>(r, c) = {static_cast<uchar>(c), static_cast<uchar>(r), 64};
    ASSERT_TRUE(cv::imwrite((dir / "big.png").string(), texture));
  }
  auto scene = json::parse(read_all(kData + "/sample/scene.json"));
  std::ofstream(dir / "small.json") << scene.dump();
  fs::copy_file(kData + "/sample/texture.png", dir / "texture.png");
  scene["objects"][0]["texture"] = "big.png";
  scene["objects"][2]["texture"] = "big.png";
  std::ofstream(dir / "big.json") << scene.dump();
  const auto args = [&](const std::string& scene_file) {
    return std::vector<std::string>{"overlay", "--no-progress", "--frames", "0:3", "--scene",
                                    scene_file, "--video", kData + "/sample/sample.mp4",
                                    "--calib", kData + "/sample/calib.yml"};
  };
  // What the process holds once its libraries are loaded, and what a small run peaks at
  // (VmPeak only grows: its last reading is within the sampling interval of the end).
  long long at_start_kb = -1, small_peak_kb = -1;
  {
    const pid_t pid = proc::start(dir, args("small.json"));
    ASSERT_GT(pid, 0);
    while (!proc::catches_sigterm(pid) && proc::status_field(pid, "VmPeak:") >= 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    at_start_kb = proc::status_field(pid, "VmSize:");
    for (long long kb; (kb = proc::status_field(pid, "VmPeak:")) >= 0;) {
      small_peak_kb = kb;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    const int status = proc::wait_for(pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << read_all(dir / "log.txt");
    ASSERT_GT(at_start_kb, 0);
    ASSERT_GT(small_peak_kb, at_start_kb);
  }
  fs::remove_all(dir / "out");
  for (const long long cap_kb :
       {at_start_kb + ((kBlasBufferBytes + kMarginBytes) >> 10),
        small_peak_kb + (kMarginBytes >> 10)}) {
    const std::string when = "cap " + std::to_string(cap_kb >> 10) + " MB";
    const pid_t pid = proc::start(dir, args("big.json"), static_cast<rlim_t>(cap_kb) << 10);
    ASSERT_GT(pid, 0);
    const int status = proc::wait_for(pid);
    const std::string log = read_all(dir / "log.txt");
    ASSERT_TRUE(WIFEXITED(status)) << when << ": killed by signal " << WTERMSIG(status) << "\n"
                                   << log;
    EXPECT_EQ(WEXITSTATUS(status), 1) << when << ": " << log;
    // One line says it, naming the step: the scene's field or the pipeline's stage.
    std::vector<std::string> lines;
    std::stringstream ss(log);
    for (std::string line; std::getline(ss, line);)
      if (line.find("out of memory") != std::string::npos ||
          line.find("Resource temporarily unavailable") != std::string::npos)  // a thread's stack
        lines.push_back(line);
    ASSERT_EQ(lines.size(), 1u) << when << ": " << log;
    const bool named = lines[0].find("objects[0].texture") != std::string::npos ||
                       (lines[0].rfind("overlay: ", 0) == 0 &&
                        lines[0].find(" failed: ") != std::string::npos);
    EXPECT_TRUE(named) << when << ": " << lines[0];
    for (const char* name : {"out/overlay.mp4", "out/poses.csv", "out/timing.json"})
      EXPECT_FALSE(fs::exists(dir / name)) << when << ": " << name;
    EXPECT_TRUE(leftovers(dir).empty()) << when;
  }
}

// A long run's memory stays flat: what a frame adds once the pipeline is warm is the rows kept
// for the reports (timing.json's stage times, the summaries' poses), which REFERENCE.md states
// as 128 bytes a frame, and the MP4 writer's index. The clip is a short synthetic one looped
// (a synth clip as long would take minutes to render); RSS is read beside the progress line's
// frame count, and the growth between two windows of the run is divided by the frames between.
TEST(Reliability, ALongRunsMemoryGrowsOnlyByTheRowsItKeeps) {
  // ASan keeps freed blocks in its quarantine and adds its own metadata: RSS then grows with
  // the allocations made, not with what the program keeps (8.6 kB a frame measured under it).
  if (kSanitized) GTEST_SKIP() << "a sanitizer's allocator grows RSS by what it quarantines";
  // The rows kept (about 500 B a frame measured, sequential: 770-1000 under a second process)
  // and the RSS readings' noise, about a megabyte over the 1700 frames between the windows
  // (page-granular, with malloc's trimming): a leak of a frame's copy (230 kB) or of a page a
  // frame still fails it by far.
  constexpr double kMaxGrowthBytesPerFrame = 2048;
  constexpr int kLoops = 25, kFramesPerLoop = 120;   // 3000 frames
  const fs::path dir = fresh_dir("rel_long_run");
  const CliRun synth =
      run_in(dir, "synth --seconds 4 --fps 30 --width 320 --height 240 --out-dir clip");
  ASSERT_EQ(synth.exit_code, 0) << synth.output;
  {
    std::vector<cv::Mat> frames;
    cv::VideoCapture in((dir / "clip/sample.mp4").string(), cv::CAP_FFMPEG);
    for (cv::Mat f; in.read(f);) frames.push_back(f.clone());
    ASSERT_EQ(static_cast<int>(frames.size()), kFramesPerLoop);
    cv::VideoWriter out((dir / "long.mp4").string(), cv::CAP_FFMPEG,
                        cv::VideoWriter::fourcc('m', 'p', '4', 'v'), 30, frames[0].size());
    ASSERT_TRUE(out.isOpened());
    for (int loop = 0; loop < kLoops; ++loop)
      for (int i = 0; i < kFramesPerLoop; ++i) {
        // Forward then backward, so that the board never jumps.
        out.write(frames[loop % 2 == 0 ? i : kFramesPerLoop - 1 - i]);
      }
  }
  // Sequential: the pipeline's queues hold a varying number of frames (230 kB each here) by
  // how the stages happen to be scheduled, which under a loaded machine moved the windows'
  // medians by more than the rows being measured; one thread holds one frame at a time.
  const pid_t pid = proc::start(dir, {"overlay", "--sequential", "--progress-every", "0.2", "--video", "long.mp4",
                                      "--calib", "clip/calib.yml", "--scene",
                                      kData + "/sample/scene.json"});
  ASSERT_GT(pid, 0);
  constexpr long kTotal = long{kLoops} * kFramesPerLoop;
  std::vector<std::pair<long, long long>> samples;  // (frames written, RSS kB)
  for (long long rss; (rss = proc::status_field(pid, "VmRSS:")) >= 0;) {
    const std::string log = read_all(dir / "log.txt");
    const auto at = log.rfind("frame ");
    if (at != std::string::npos) {
      const long frames = std::atol(log.c_str() + at + 6);
      if (frames > 0 && frames < kTotal && (samples.empty() || samples.back().first != frames))
        samples.emplace_back(frames, rss);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const int status = proc::wait_for(pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << read_all(dir / "log.txt");
  // Each window's median frame and median RSS: one reading is off by the frames that happen
  // to be in the queues then (230 kB each here).
  const auto window = [&](double from, double to) {
    std::vector<long> frames;
    std::vector<long long> rss;
    for (const auto& [f, kb] : samples)
      if (static_cast<double>(f) >= from * static_cast<double>(kTotal) &&
          static_cast<double>(f) <= to * static_cast<double>(kTotal)) {
        frames.push_back(f);
        rss.push_back(kb);
      }
    if (frames.empty()) return std::pair<long, long long>{0, 0};
    std::sort(rss.begin(), rss.end());
    return std::pair<long, long long>{frames[frames.size() / 2], rss[rss.size() / 2]};
  };
  const auto early = window(0.2, 0.35), late = window(0.8, 0.95);
  ASSERT_GT(early.first, 0) << "no progress line between 20 and 35 % of the run";
  ASSERT_GT(late.first - early.first, kTotal / 3) << "too few progress lines";
  const double per_frame = 1024.0 * static_cast<double>(late.second - early.second) /
                           static_cast<double>(late.first - early.first);
  EXPECT_LT(per_frame, kMaxGrowthBytesPerFrame)
      << "RSS " << early.second << " kB at frame " << early.first << ", " << late.second
      << " kB at frame " << late.first;
  std::printf("RSS %lld kB at frame %ld, %lld kB at frame %ld: %.0f bytes a frame\n", early.second,
              early.first, late.second, late.first, per_frame);
}
