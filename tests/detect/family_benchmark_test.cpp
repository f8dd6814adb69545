// Every AprilTag family as exact as the classic ones (issue: tags across frames, item 5), on
// ViSP's rendered benchmark (visp-images-data, AprilTag/benchmark/640x480: one image a family,
// five tags with their true poses cMo_ID.txt): the worst rotation error of artrack's pose
// (corner re-fit, `auto` solver) against OpenCV's IPPE_SQUARE on the same corners, decimate 2.
//
// The benchmark's camera is K = (700, 700, 320, 240) in the pixel-edge convention (see
// pixel_convention_test.cpp): (700, 700, 319.5, 239.5) in artrack's. Each tag is 0.25 m wide
// in total (ids 0-2) or 0.125 m (ids 3-4), so its quad is that times width_at_border /
// total_width (fitted to the true poses: within 1 % for every family).
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "artrack/core/metrics.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/targets.hpp"

namespace artrack::detect {
namespace {

const std::string kDir = "/usr/share/visp-images-data/ViSP-images/AprilTag/benchmark/640x480/";

struct Family {
  const char* name;
  const char* file;
};
constexpr Family kFamilies[] = {
    {"tag16h5", "tag16_05"},          {"tagCircle21h7", "tag21_07"},
    {"tag25h9", "tag25_09"},          {"tag36h11", "tag36_11"},
    {"tagStandard41h12", "tag41_12"}, {"tagCustom48h12", "tag48_12"},
    {"tagCircle49h12", "tag49_12"},   {"tagStandard52h13", "tag52_13"}};

Mat3 true_rotation(int id) {
  std::ifstream f(kDir + "cMo_" + std::to_string(id) + ".txt");
  Mat3 r;
  double row[4];
  for (int i = 0; i < 3; ++i) {
    for (double& v : row) f >> v;
    r.row(i) << row[0], row[1], row[2];
  }
  return r;
}

struct Worst {
  double ours = 0, ippe = 0;
  int tags = 0;
};

// The worst rotation errors over a family's five tags. ViSP's tag frame differs from ours by a
// fixed axis flip: `frame` maps ours to ViSP's (found once, on tag36h11).
Worst family_worst(const Family& fam, bool refine, const Mat3& frame) {
  const cv::Mat image = cv::imread(kDir + fam.file + std::string("_640x480.png"), cv::IMREAD_GRAYSCALE);
  AprilTagOptions options;
  options.family = fam.name;
  options.refine_corners = refine;
  std::string error;
  const auto detector = AprilTagDetector::create(options, &error);
  const auto pattern = tag_image(fam.name, 0);
  Worst w;
  if (image.empty() || !detector || !pattern) return w;
  const Camera camera{700, 700, 319.5, 239.5};
  const cv::Matx33d k(700, 0, 319.5, 0, 700, 239.5, 0, 0, 1);
  for (const auto& t : detector->detect(image)) {
    if (t.id < 0 || t.id > 4) continue;
    const double size = (t.id <= 2 ? 0.25 : 0.125) * pattern->width_at_border / pattern->total_width;
    std::vector<Vec3> object;
    std::vector<Vec2> normalized;
    for (int c = 0; c < 4; ++c) {
      object.push_back(tag_corner(size, c));
      normalized.push_back(camera.normalized_from_pixel({t.corners[c].x, t.corners[c].y}));
    }
    const PoseResult ours = solve(Method::automatic, object, normalized);
    // IPPE_SQUARE's order: (-s/2, s/2), (s/2, s/2), (s/2, -s/2), (-s/2, -s/2): ours 3, 2, 1, 0.
    std::vector<cv::Point3d> square;
    std::vector<cv::Point2d> pixels;
    for (int c : {3, 2, 1, 0}) {
      square.emplace_back(object[c].x(), object[c].y(), 0);
      pixels.push_back(t.corners[c]);
    }
    cv::Mat rvec, tvec;
    cv::solvePnP(square, pixels, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE_SQUARE);
    cv::Mat rm;
    cv::Rodrigues(rvec, rm);
    Mat3 ippe;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) ippe(i, j) = rm.at<double>(i, j);
    const Mat3 truth = true_rotation(t.id) * frame.transpose();
    w.ours = std::max(w.ours, rotation_error_rad(truth, ours.cam_from_object.rotation) * 180 / M_PI);
    w.ippe = std::max(w.ippe, rotation_error_rad(truth, ippe) * 180 / M_PI);
    ++w.tags;
  }
  return w;
}

// Measured: with the re-fit every family's worst error is 0.31-0.59 deg (reversed-border
// families 1.00 -> 0.50 for 21h7 and 41h12, 0.86 -> 0.59 for 48h12, 0.75 -> 0.59 for 49h12,
// 0.84 -> 0.59 for 52h13), at or below IPPE_SQUARE's on 6 families and within 0.013 deg of it on
// tag36h11 and tagCircle49h12.
constexpr double kSameAsIppeDeg = 0.02;
constexpr double kWorstDeg = 0.65;

TEST(FamilyBenchmark, EveryFamilysWorstRotationErrorIsAtMostIppeSquares) {
  if (!std::filesystem::exists(kDir + "tag36_11_640x480.png"))
    GTEST_SKIP() << "visp-images-data not installed";
  // ViSP's tag frame against ours, from tag36h11's tag 0 (our pose, rounded to the nearest
  // signed permutation of the axes).
  Mat3 frame = Mat3::Identity();
  {
    const Family classic = kFamilies[3];
    const cv::Mat image = cv::imread(kDir + classic.file + std::string("_640x480.png"), cv::IMREAD_GRAYSCALE);
    std::string error;
    const auto found = AprilTagDetector::create({}, &error)->detect(image);
    ASSERT_FALSE(found.empty());
    const auto& t = found[0];
    const double size = (t.id <= 2 ? 0.25 : 0.125) * 8 / 10;
    std::vector<Vec3> object;
    std::vector<Vec2> normalized;
    const Camera camera{700, 700, 319.5, 239.5};
    for (int c = 0; c < 4; ++c) {
      object.push_back(tag_corner(size, c));
      normalized.push_back(camera.normalized_from_pixel({t.corners[c].x, t.corners[c].y}));
    }
    const Mat3 ours = solve(Method::automatic, object, normalized).cam_from_object.rotation;
    const Mat3 f = ours.transpose() * true_rotation(t.id);  // ours * f = ViSP's
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) frame(i, j) = std::round(f(i, j));
    frame.transposeInPlace();  // truth * frame^T is ours
  }
  std::printf("| family | tags | worst rot. error, no re-fit: ours / IPPE_SQUARE (deg) | with re-fit: ours / IPPE_SQUARE |\n|---|---|---|---|\n");
  for (const Family& fam : kFamilies) {
    const Worst raw = family_worst(fam, false, frame);
    const Worst refit = family_worst(fam, true, frame);
    std::printf("| %s | %d | %.3f / %.3f | %.3f / %.3f |\n", fam.name, refit.tags, raw.ours, raw.ippe,
                refit.ours, refit.ippe);
    EXPECT_EQ(refit.tags, 5) << fam.name;
    // Our pose is the reprojection-error minimum (Levenberg-Marquardt from it does not move it,
    // measured); IPPE_SQUARE's is its closed form, not refined: on these renders (each tag off
    // its true pose by up to 0.3 px) either may come out ahead by a hundredth of a degree.
    EXPECT_LE(refit.ours, refit.ippe + kSameAsIppeDeg) << fam.name;
    EXPECT_LE(refit.ours, kWorstDeg) << fam.name;
    if (std::string(fam.name).find("Standard") != std::string::npos ||
        std::string(fam.name).find("Circle") != std::string::npos ||
        std::string(fam.name).find("Custom") != std::string::npos) {
      // The reversed-border families: the re-fit now works for them (it did nothing before).
      EXPECT_LT(refit.ours, raw.ours - 0.1) << fam.name;
    }
  }
}

}  // namespace
}  // namespace artrack::detect
