// Detection conventions and accuracy: AprilTag corner order and bias (decimate 1 and 2) on the
// bundled sample with its ground truth, real chessboard photos against their calibration's
// own extrinsics, video sources, calibration files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "artrack/core/metrics.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/detect/chessboard.hpp"
#include "artrack/detect/targets.hpp"
#include "artrack/detect/video_source.hpp"

namespace artrack::detect {
namespace {

const std::string kData = ARTRACK_DATA_DIR;

std::vector<Pose> ground_truth() {
  std::ifstream file(kData + "/sample/ground_truth.csv");
  std::string line;
  std::getline(file, line);
  std::vector<Pose> poses;
  while (std::getline(file, line)) {
    std::stringstream ss(line);
    double v[8];
    for (double& x : v) {
      std::string tok;
      std::getline(ss, tok, ',');
      x = std::stod(tok);
    }
    poses.emplace_back(rotation_from_rodrigues(Vec3(v[2], v[3], v[4])), Vec3(v[5], v[6], v[7]));
  }
  return poses;
}

struct CornerStats {
  double max_mean_offset = 0, rms = 0;
  int detections = 0, frames = 0;
};

CornerStats corner_stats(float decimate, bool refine) {
  const auto truth = ground_truth();
  std::string error;
  auto source = open_video_source(kData + "/sample/sample.mp4", &error);
  EXPECT_TRUE(source) << error;
  AprilTagOptions options;
  options.quad_decimate = decimate;
  options.refine_corners = refine;
  auto detector = AprilTagDetector::create(options, &error);
  const auto calib = load_calibration(kData + "/sample/calib.yml", &error);
  EXPECT_TRUE(calib) << error;
  CornerStats stats;
  double sum[4][2] = {}, sq = 0;
  cv::Mat frame, gray;
  while (source && source->read(frame) == ReadStatus::frame && stats.frames < 300) {
    const Pose& cam_from_board = truth.at(stats.frames++);
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    for (const TagDetection& t : detector->detect(gray)) {
      ++stats.detections;
      // The sample's board: ids 0..3 at (-+4 cm, +-4 cm), 5 cm tags (artrack synth).
      const Vec3 centre(t.id % 2 ? 0.04 : -0.04, t.id < 2 ? 0.04 : -0.04, 0);
      for (int k = 0; k < 4; ++k) {
        const Vec2 expected =
            calib->camera.project(cam_from_board * (centre + tag_corner(0.05, k)));
        const double dx = t.corners[k].x - expected.x(), dy = t.corners[k].y - expected.y();
        sum[k][0] += dx;
        sum[k][1] += dy;
        sq += dx * dx + dy * dy;
      }
    }
  }
  const int per_corner = std::max(1, stats.detections);
  for (auto& s : sum)
    stats.max_mean_offset =
        std::max({stats.max_mean_offset, std::abs(s[0] / per_corner), std::abs(s[1] / per_corner)});
  stats.rms = std::sqrt(sq / (4.0 * per_corner));
  return stats;
}

// Measured: libapriltag's own corners, after the half-pixel shift, are off by up to 0.016 px on
// average (rms 0.08 px); re-fitted corners by 0.006 px (rms 0.055 px), at decimate 1 and 2.
// Without the shift every corner would be half a pixel off; with corner order wrong, pixels.
TEST(AprilTag, CornersFollowDesignOrderWithoutBiasAtDecimate1And2) {
  for (float decimate : {1.0f, 2.0f}) {
    const CornerStats raw = corner_stats(decimate, false);
    const CornerStats refined = corner_stats(decimate, true);
    EXPECT_EQ(raw.frames, 300);
    EXPECT_EQ(raw.detections, 4 * 300) << "every tag in every frame";
    EXPECT_LT(raw.max_mean_offset, 0.05) << "decimate " << decimate;
    EXPECT_LT(raw.rms, 0.12);
    EXPECT_LT(refined.max_mean_offset, 0.02);
    EXPECT_LT(refined.rms, 0.08);
    EXPECT_LT(refined.rms, raw.rms);
  }
}

TEST(AprilTag, RefinedCornersAreExactOnSharpAndBlurredFrontalTags) {
  const auto tag = tag_image("tag36h11", 7);
  ASSERT_TRUE(tag);
  for (int cell : {6, 12})
    for (double blur : {0.0, 1.2}) {
      cv::Mat big;
      cv::resize(tag->cells, big, cv::Size(cell * tag->total_width, cell * tag->total_width), 0, 0,
                 cv::INTER_NEAREST);
      cv::Mat image(480, 640, CV_8UC1, cv::Scalar(255));
      big.copyTo(image(cv::Rect(200, 100, big.cols, big.rows)));
      if (blur > 0) cv::GaussianBlur(image, image, cv::Size(0, 0), blur);
      std::string error;
      auto detector = AprilTagDetector::create({}, &error);
      const auto found = detector->detect(image);
      ASSERT_EQ(found.size(), 1u);
      EXPECT_EQ(found[0].id, 7);
      // The black square spans cells 1..8: pixel edges at 200 + cell - 0.5 etc.
      const double left = 200 + cell - 0.5, right = 200 + 9 * cell - 0.5;
      const double top = 100 + cell - 0.5, bottom = 100 + 9 * cell - 0.5;
      const double ex[4] = {left, right, right, left}, ey[4] = {bottom, bottom, top, top};
      for (int k = 0; k < 4; ++k) {
        EXPECT_NEAR(found[0].corners[k].x, ex[k], 0.02) << "corner " << k;
        EXPECT_NEAR(found[0].corners[k].y, ey[k], 0.02) << "corner " << k;
      }
    }
}

TEST(AprilTag, RejectsBadOptions) {
  std::string error;
  AprilTagOptions options;
  options.family = "tag99h1";
  EXPECT_FALSE(AprilTagDetector::create(options, &error));
  EXPECT_NE(error.find("family"), std::string::npos);
  options = {};
  options.quad_decimate = 0.5f;
  EXPECT_FALSE(AprilTagDetector::create(options, &error));
  options = {};
  options.max_hamming = 3;
  EXPECT_FALSE(AprilTagDetector::create(options, &error));
}

// OpenCV's left01-14.jpg (9x6 inner corners, 25 mm squares) with left_intrinsics.yml, which
// holds calibrateCamera's own extrinsics for its 13 views: our per-image pose must agree.
// Measured: at most 0.055 deg and 0.13 mm apart.
TEST(Chessboard, RealPhotosAgreeWithTheCalibrationsExtrinsics) {
  const std::string dir = kData + "/opencv_left/";
  std::string error;
  const auto calib = load_calibration(dir + "left_intrinsics.yml", &error);
  ASSERT_TRUE(calib) << error;
  cv::FileStorage fs(dir + "left_intrinsics.yml", cv::FileStorage::READ);
  cv::Mat extrinsics;
  fs["extrinsic_parameters"] >> extrinsics;
  ASSERT_EQ(extrinsics.rows, 13);
  TargetModel board;
  board.kind = TargetModel::Kind::chessboard;
  board.cols = 9;
  board.rows = 6;
  board.square = 0.025;
  const auto object = chessboard_points(board);
  const cv::Mat k = camera_matrix(calib->camera);
  const cv::Mat dist = distortion_vector(calib->camera);
  int row = 0;
  for (int index : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    char name[32];
    std::snprintf(name, sizeof name, "left%02d.jpg", index);
    const cv::Mat gray = cv::imread(dir + name, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty()) << name;
    const auto corners = detect_chessboard(gray, 9, 6);
    ASSERT_TRUE(corners) << name;
    std::vector<cv::Point2d> undistorted;
    cv::undistortPoints(*corners, undistorted, k, dist);
    std::vector<Vec2> image;
    for (const auto& p : undistorted) image.emplace_back(p.x, p.y);
    const PoseResult solved = solve(Method::automatic, object, image);
    ASSERT_TRUE(solved.ok()) << name;
    const Pose truth(
        rotation_from_rodrigues(Vec3(extrinsics.at<double>(row, 0), extrinsics.at<double>(row, 1),
                                     extrinsics.at<double>(row, 2))),
        Vec3(extrinsics.at<double>(row, 3), extrinsics.at<double>(row, 4),
             extrinsics.at<double>(row, 5)));
    EXPECT_LT(rotation_error_rad(truth.rotation, solved.cam_from_object.rotation) * 180 / M_PI,
              0.1)
        << name;
    EXPECT_LT((truth.translation - solved.cam_from_object.translation).norm(), 0.0005) << name;
    ++row;
  }
}

TEST(VideoSource, CountsFramesByDecodingAndSkipsCorruptImages) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(::testing::TempDir()) / "artrack_sequence";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const cv::Mat image(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  for (int i = 0; i < 5; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%04d.png", i);
    if (i == 2) {
      std::ofstream(dir / name) << "not a png";
    } else {
      cv::imwrite((dir / name).string(), image);
    }
  }
  for (const std::string& path : {(dir / "%04d.png").string(), dir.string()}) {
    std::string error;
    auto source = open_video_source(path, &error);
    ASSERT_TRUE(source) << error;
    int frames = 0, corrupt = 0;
    cv::Mat frame;
    for (ReadStatus s; (s = source->read(frame)) != ReadStatus::end;) {
      if (s == ReadStatus::frame) {
        ++frames;
        EXPECT_EQ(frame.size(), cv::Size(64, 48));
      } else {
        ++corrupt;
        EXPECT_NE(source->current_name().find("0002.png"), std::string::npos);
      }
    }
    EXPECT_EQ(frames, 4) << path;
    EXPECT_EQ(corrupt, 1) << path;
  }
  std::string error;
  EXPECT_FALSE(open_video_source((dir / "missing.mp4").string(), &error));
  EXPECT_NE(error.find("missing.mp4"), std::string::npos);
  std::ofstream(dir / "fake.mp4") << "this is not a video";
  EXPECT_FALSE(open_video_source((dir / "fake.mp4").string(), &error));
  EXPECT_NE(error.find("fake.mp4"), std::string::npos);
}

TEST(Calibration, NamesTheFieldAtFault) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(::testing::TempDir());
  auto write = [&](const char* name, const char* text) {
    std::ofstream(dir / name) << text;
    return (dir / name).string();
  };
  std::string error;
  EXPECT_FALSE(load_calibration(write("c1.yml", "%YAML:1.0\n---\nimage_width: 640\n"), &error));
  EXPECT_NE(error.find("camera_matrix: is missing"), std::string::npos) << error;
  EXPECT_FALSE(load_calibration(
      write("c2.yml",
            "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n"
            "   dt: d\n   data: [ 0., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
            "image_width: 640\nimage_height: 480\n"),
      &error));
  EXPECT_NE(error.find("camera_matrix: fx and fy"), std::string::npos) << error;
  EXPECT_FALSE(load_calibration(
      write("c3.yml",
            "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n"
            "   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"),
      &error));
  EXPECT_NE(error.find("image_width"), std::string::npos) << error;
  EXPECT_FALSE(load_calibration(write("c4.yml", "{{{ not yaml"), &error));
  EXPECT_NE(error.find("c4.yml"), std::string::npos) << error;
  EXPECT_FALSE(load_calibration((dir / "none.yml").string(), &error));
  EXPECT_NE(error.find("none.yml: no such file"), std::string::npos) << error;
}

// The reader is ours (calibration_reader.hpp): it must read whatever OpenCV's FileStorage
// writes, in YAML and XML, with the fields calibrateCamera's samples add around ours
// (strings, scalars, big matrices, nested maps and sequences), to the last bit (OpenCV writes
// 17 significant digits); also with CRLF line ends and a byte order mark.
TEST(Calibration, ReadsWhatOpenCVsFileStorageWrites) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(::testing::TempDir());
  std::mt19937 rng(11);
  // Lenses that stay invertible over the 1280x960 image (the reader refuses the others).
  std::uniform_real_distribution<double> f(800, 2000), c(-60, 60), k(-0.1, 0.1), p(-1e-3, 1e-3);
  for (int trial = 0; trial < 20; ++trial) {
    Camera cam;
    cam.fx = f(rng);
    cam.fy = cam.fx * (1 + p(rng));
    cam.cx = 640 + c(rng);
    cam.cy = 480 + c(rng);
    cam.dist = {k(rng), k(rng) * 0.1, p(rng), p(rng), k(rng) * 0.01};
    const int width = 1280, height = 960;
    const bool column = trial % 2 == 0;  // 5x1 as calibrateCamera writes it, or 1x5
    for (const char* ext : {".yml", ".xml", ".yaml"}) {
      const std::string path = (dir / ("rt" + std::to_string(trial) + ext)).string();
      {
        cv::FileStorage out(path, cv::FileStorage::WRITE);
        out << "calibration_time" << "Tue Dec 15 12:00:00 2026";
        out << "nframes" << 13 << "image_width" << width << "image_height" << height;
        out << "aspectRatio" << 1.0 << "flags" << 2;
        out << "camera_matrix" << camera_matrix(cam);
        const cv::Mat d = distortion_vector(cam);
        out << "distortion_coefficients" << (column ? cv::Mat(d.t()) : d);
        cv::Mat extrinsics(13, 6, CV_64F);
        cv::randu(extrinsics, -1, 1);
        out << "extrinsic_parameters" << extrinsics;
        out << "image_points" << cv::Mat(54, 13, CV_32FC2, cv::Scalar(1.5f, 2.5f));
        out << "board" << "{" << "width" << 9 << "height" << 6 << "squares" << "[" << 1 << 2 << "]"
            << "}";
      }
      if (trial == 0 && std::string(ext) == ".yaml") {  // as a Windows editor saves it
        std::ifstream in(path, std::ios::binary);
        std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        size_t at = 0;
        while ((at = text.find('\n', at)) != std::string::npos) text.replace(at, 1, "\r\n"), at += 2;
        std::ofstream(path, std::ios::binary) << "\xEF\xBB\xBF" << text;
      }
      std::string error;
      const auto calib = load_calibration(path, &error);
      ASSERT_TRUE(calib) << path << ": " << error;
      EXPECT_EQ(calib->image_width, width);
      EXPECT_EQ(calib->image_height, height);
      EXPECT_EQ(calib->camera.fx, cam.fx) << path;
      EXPECT_EQ(calib->camera.fy, cam.fy) << path;
      EXPECT_EQ(calib->camera.cx, cam.cx) << path;
      EXPECT_EQ(calib->camera.cy, cam.cy) << path;
      for (int i = 0; i < 5; ++i) EXPECT_EQ(calib->camera.dist[i], cam.dist[i]) << path << " " << i;
    }
  }
}

// Malformed text ends in an error that names the file, the line and what is wrong; none of
// these reaches a parser that could loop (one like the last did, in OpenCV's).
TEST(Calibration, MalformedTextIsRefusedWithItsLine) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(::testing::TempDir());
  const std::string k = "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n";
  const std::string size = "image_width: 640\nimage_height: 480\n";
  const struct {
    std::string text, expected;
  } cases[] = {
      {"%YAML:1.0\n---\n# c\n   rows: 3\n", "line 4: an indented line before any"},
      {"%YAML:1.0\n" + k + "   data: [ 5e2, 0, 320, 0, 5e2, 240, 0, 0,\n" + size,
       "line 6: a '[' or '{' that is never closed"},
      {"%YAML:1.0\n" + k + "   data: [ 5e2, 0, 320, 0, 5e2, 240, 0, 0, 1 }\n" + size,
       "line 6: unbalanced"},
      {"%YAML:1.0\n" + k + "   data: [ 5e2, 0, 320, 0, five, 240, 0, 0, 1 ]\n" + size,
       "camera_matrix: line 6: data: \"five\" is not a number"},
      {"%YAML:1.0\n" + k + "   data: [ 5e2, 0, 320, 0, 5e2, 240, 0, 0 ]\n" + size,
       "camera_matrix: line 6: data: holds 8 numbers, rows x cols is 9"},
      {"%YAML:1.0\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: 3d\n"
       "   data: [ 1, 2, 3 ]\n" + size,
       "camera_matrix: line 5: dt: \"3d\" is not a single-channel"},
      {"%YAML:1.0\n" + size + "image_width: 320\n", "line 4: image_width: given twice"},
      {"%YAML:1.0\n" + k + "  data: [ 1 ]\n", "line 6: indentation does not match"},
      {"%YAML:1.0\nthis is not yaml\n", "line 2: expected \"name: value\""},
      {"%YAML:1.0\n\tcamera_matrix: 1\n", "line 2: a tab in the indentation"},
      {"{\"camera_matrix\": 1}", "JSON calibration files are not read"},
      {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<image_width>640</image_height>\n",
       "line 3: </image_height> closes <image_width>"},
      {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<image_width>640\n", "is never closed"},
      {"<?xml version=\"1.0\"?>\n<storage></storage>\n", "line 2: the root element must be"},
      {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<camera_matrix type_id=\"opencv-matrix\">"
       "<rows>3</rows><cols>3</cols><dt>d</dt>\n<data>1 2 3</data></camera_matrix>\n"
       "</opencv_storage>\n",
       "camera_matrix: line 4: data: holds 3 numbers"},
      {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<!-- never closed\n", "never closed"},
  };
  int n = 0;
  for (const auto& test : cases) {
    const std::string path = (dir / ("bad" + std::to_string(n++) + ".yml")).string();
    std::ofstream(path) << test.text;
    std::string error;
    EXPECT_FALSE(load_calibration(path, &error)) << test.text;
    EXPECT_NE(error.find(path + ": "), std::string::npos) << error;
    EXPECT_NE(error.find(test.expected), std::string::npos) << test.text << "\n -> " << error;
  }
}

}  // namespace
}  // namespace artrack::detect

#include "artrack/detect/blobs.hpp"

namespace artrack::detect {
namespace {

// Gaussian spots at known sub-pixel positions, bright on dark and dark on bright, with noise.
TEST(Blobs, CentroidsOfSpotsAreSubPixelAccurate) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(40, 600), v(40, 440);
  for (bool bright : {true, false}) {
    std::vector<cv::Point2d> truth;
    cv::Mat image(480, 640, CV_32F, cv::Scalar(bright ? 30 : 220));
    for (int k = 0; k < 12; ++k) {
      const cv::Point2d c(u(rng), v(rng));
      bool apart = true;
      for (const auto& t : truth) apart = apart && cv::norm(t - c) > 30;
      if (!apart) continue;
      truth.push_back(c);
      for (int y = static_cast<int>(c.y) - 8; y <= static_cast<int>(c.y) + 8; ++y)
        for (int x = static_cast<int>(c.x) - 8; x <= static_cast<int>(c.x) + 8; ++x) {
          const double g =
              std::exp(-((x - c.x) * (x - c.x) + (y - c.y) * (y - c.y)) / (2 * 2.0 * 2.0));
          image.at<float>(y, x) += static_cast<float>((bright ? 200 : -180) * g);
        }
    }
    cv::Mat noise(image.size(), CV_32F);
    cv::randn(noise, 0, 2.0);
    image += noise;
    cv::Mat gray;
    image.convertTo(gray, CV_8U);
    BlobOptions options;
    options.bright = bright;
    const auto found = detect_blobs(gray, options);
    ASSERT_EQ(found.size(), truth.size()) << (bright ? "bright" : "dark");
    for (const auto& t : truth) {
      double nearest = 1e9;
      for (const auto& f : found) nearest = std::min(nearest, cv::norm(f - t));
      EXPECT_LT(nearest, 0.05) << t;
    }
  }
}

}  // namespace
}  // namespace artrack::detect
