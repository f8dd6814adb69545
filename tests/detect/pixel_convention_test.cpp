// The pixel convention of libapriltag 3.3's corners, settled from two sides (issue: tags across
// frames, item 6).
//
// From its source (apriltag_quad_thresh.c, compute_lfps): boundary points between a black and
// a white pixel are stored at twice their index-space position, then "x = p->x * .5 + delta"
// with "delta = 0.5; // adjust for pixel center bias": the lines are fitted, and the corners
// reported, in coordinates where pixel i spans [i, i+1] (its centre at i + 0.5). Decimation
// keeps that: quad corners are mapped back as (p - 0.5) * d + 0.5 (apriltag.c), the centre of
// the full-resolution pixel the point-sampled decimated pixel came from. OpenCV's convention
// (calibrateCamera, cornerSubPix, solvePnP, remap) puts pixel centres at integers, so artrack
// subtracts 0.5 (apriltag_detector.cpp).
//
// From images not made by artrack's renderer: (1) a tag pasted as pixel blocks, whose edges lie
// exactly between two pixels; (2) ViSP's rendered AprilTag benchmark, whose intrinsics
// (700, 700, 320, 240 for 640x480) put the image centre at 320, the pixel-edge convention of
// the renderer it came from: its true projections sit 0.5 px right of and below OpenCV's.
#include <gtest/gtest.h>

#include <filesystem>
#include <vector>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "artrack/detect/apriltag_detector.hpp"

namespace artrack::detect {
namespace {

// Mean corner offset (pixels, OpenCV convention) of a tag36h11 pasted as pixel blocks at an
// odd offset, sharp: its black square's edges lie exactly between two pixels.
cv::Point2d pasted_tag_offset(const AprilTagOptions& options, int cell) {
  const auto tag = tag_image("tag36h11", 3);
  cv::Mat big;
  cv::resize(tag->cells, big, cv::Size(cell * tag->total_width, cell * tag->total_width), 0, 0,
             cv::INTER_NEAREST);
  cv::Mat image(480, 640, CV_8UC1, cv::Scalar(255));
  big.copyTo(image(cv::Rect(211, 143, big.cols, big.rows)));
  std::string error;
  const auto found = AprilTagDetector::create(options, &error)->detect(image);
  if (found.size() != 1) return {1e9, 1e9};
  // The black square spans cells 1..8: in OpenCV's convention (pixel centres at integers) its
  // edges are at 211 + cell - 0.5, 211 + 9 cell - 0.5, and the same from 143 in y.
  const double left = 211 + cell - 0.5, right = 211 + 9 * cell - 0.5;
  const double top = 143 + cell - 0.5, bottom = 143 + 9 * cell - 0.5;
  const double ex[4] = {left, right, right, left}, ey[4] = {bottom, bottom, top, top};
  cv::Point2d mean(0, 0);
  for (int k = 0; k < 4; ++k)
    mean += cv::Point2d(found[0].corners[k].x - ex[k], found[0].corners[k].y - ey[k]) / 4;
  return mean;
}

TEST(PixelConvention, LibapriltagsQuadFitIsInThePixelEdgeConvention) {
  for (int cell : {5, 8}) {
    // Its line fit alone (no decimation, no edge refinement, no re-fit of ours): after the
    // half-pixel shift, exactly on the edges.
    AprilTagOptions fit_only;
    fit_only.quad_decimate = 1;
    fit_only.refine_edges = false;
    fit_only.refine_corners = false;
    const cv::Point2d fit = pasted_tag_offset(fit_only, cell);
    EXPECT_NEAR(fit.x, 0, 1e-3) << "cell " << cell;
    EXPECT_NEAR(fit.y, 0, 1e-3) << "cell " << cell;
    // libapriltag's own edge refinement (its default) pulls them 1/8 px up and left, at
    // decimate 1 and 2 alike; artrack's re-fit (refine_corners, the default) takes that out.
    for (float decimate : {1.0f, 2.0f}) {
      AprilTagOptions refined_edges;
      refined_edges.quad_decimate = decimate;
      refined_edges.refine_corners = false;
      const cv::Point2d edges = pasted_tag_offset(refined_edges, cell);
      EXPECT_NEAR(edges.x, -0.125, 0.03) << "cell " << cell << " decimate " << decimate;
      EXPECT_NEAR(edges.y, -0.125, 0.03) << "cell " << cell << " decimate " << decimate;
      AprilTagOptions ours;
      ours.quad_decimate = decimate;
      const cv::Point2d refit = pasted_tag_offset(ours, cell);
      EXPECT_NEAR(refit.x, 0, 0.02) << "cell " << cell << " decimate " << decimate;
      EXPECT_NEAR(refit.y, 0, 0.02) << "cell " << cell << " decimate " << decimate;
    }
  }
}

// ViSP's benchmark (visp-images-data, AprilTag/benchmark/640x480): five tag36h11 tags with
// their true poses (cMo_ID.txt; 0.2 m tags for ids 0-2 and 0.1 m for 3-4, as the true corners
// file fits). Our corners against the true projections with ViSP's K as given, and with its
// principal point moved by -0.5 px (the same camera in OpenCV's convention).
TEST(PixelConvention, VispsRenderedBenchmarkIsInThePixelEdgeConvention) {
  const std::string dir = "/usr/share/visp-images-data/ViSP-images/AprilTag/benchmark/640x480/";
  if (!std::filesystem::exists(dir + "tag36_11_640x480.png"))
    GTEST_SKIP() << "visp-images-data not installed";
  const cv::Mat image = cv::imread(dir + "tag36_11_640x480.png", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(image.empty());
  std::string error;
  const auto found = AprilTagDetector::create({}, &error)->detect(image);
  ASSERT_EQ(found.size(), 5u);
  cv::Point2d as_given(0, 0), shifted(0, 0);
  for (const auto& t : found) {
    ASSERT_GE(t.id, 0);
    ASSERT_LE(t.id, 4);
    std::ifstream f(dir + "cMo_" + std::to_string(t.id) + ".txt");
    double m[16];
    for (double& v : m) ASSERT_TRUE(f >> v);
    const double half = (t.id <= 2 ? 0.2 : 0.1) / 2;
    // The tag's corners projected with ViSP's K; each detected corner against the nearest one
    // (the tag frames' axis conventions differ; the convention is what is measured here).
    std::vector<cv::Point2d> projected;
    for (double ox : {-half, half})
      for (double oy : {-half, half}) {
        const double x = m[0] * ox + m[1] * oy + m[3];
        const double y = m[4] * ox + m[5] * oy + m[7];
        const double z = m[8] * ox + m[9] * oy + m[11];
        projected.emplace_back(700 * x / z + 320, 700 * y / z + 240);
      }
    for (const cv::Point2d& c : t.corners) {
      cv::Point2d given = projected[0];
      for (const auto& p : projected)
        if (cv::norm(c - p) < cv::norm(c - given)) given = p;
      const cv::Point2d opencv = given - cv::Point2d(0.5, 0.5);
      as_given += (c - given) / 20.0;
      shifted += (c - opencv) / 20.0;
    }
  }
  RecordProperty("mean_offset_to_visp_as_given",
                 std::to_string(as_given.x) + " " + std::to_string(as_given.y));
  RecordProperty("mean_offset_to_visp_in_opencv_convention",
                 std::to_string(shifted.x) + " " + std::to_string(shifted.y));
  // As given, our corners sit about half a pixel up and left of ViSP's projections (measured
  // -0.63, -0.51); with the principal point in OpenCV's convention they agree to the
  // benchmark's own per-tag spread (measured -0.13, -0.01; each tag is off its true pose by
  // up to 0.3 px, and ViSP's own corners file is off by the same, below).
  EXPECT_GT(cv::norm(as_given), 0.6);
  EXPECT_LT(cv::norm(shifted), 0.2);
  // ViSP's "true corners" file is libapriltag's raw output in its own convention: our
  // corners + 0.5 px, to the re-fit's few hundredths.
  std::ifstream corners(dir + "corners_tag36_11.txt");
  double worst_file = 0;
  int matched = 0;
  for (int id; corners >> id;) {
    for (int k = 0; k < 4; ++k) {
      cv::Point2d p;
      ASSERT_TRUE(corners >> p.x >> p.y);
      for (const auto& t : found)
        if (t.id == id) {
          double nearest = 1e9;
          for (const auto& c : t.corners)
            nearest = std::min(nearest, cv::norm(c + cv::Point2d(0.5, 0.5) - p));
          worst_file = std::max(worst_file, nearest);
          ++matched;
        }
    }
  }
  EXPECT_EQ(matched, 20);
  RecordProperty("worst_offset_to_visp_corners_file", std::to_string(worst_file));
  EXPECT_LT(worst_file, 0.25);
}

}  // namespace
}  // namespace artrack::detect
