// Guided tag detection against the whole-frame scan, corner by corner (detect/tag_guide.hpp):
// a tag found by both has the same corners to within kSameCornerPx, on seeded rendered frames
// (tests/common/tag_board_render.hpp) and on a real photo; and a tag coming out from behind an
// occluder is searched, from its board's pose, in the first frame it is whole in view.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "artrack/core/synthetic.hpp"
#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/tag_guide.hpp"
#include "common/tag_board_render.hpp"

namespace artrack::detect {
namespace {

constexpr double kSameCornerPx = 0.01;

// Guided detection as the pipeline runs it: the detector's options and decimation, planned two frames back from two records of the same frame (no motion:
// the tightest regions), and only the regions' pixels converted to grey (the rest of the
// buffer is whatever it held: noise here).
struct Compared {
  std::vector<TagDetection> whole, guided;
  double worst_px = 0;
  int missing = 0;  // found whole, not guided
};
Compared compare(const AprilTagDetector& detector, const cv::Mat& gray,
                 const TagPredictor& predictor = {}) {
  Compared c;
  c.whole = detector.detect(gray);
  TagGuide guide({}, gray.size(), 2, detector.options().quad_decimate);
  if (predictor) guide.set_predictor(predictor);
  guide.record(1, {}, c.whole);
  guide.record(3, {}, c.whole);
  const DetectionPlan plan = guide.plan(5);
  EXPECT_FALSE(plan.full);
  if (plan.full) return c;
  cv::Mat buffer(gray.size(), CV_8UC1);
  cv::randu(buffer, 0, 256);
  for (const cv::Rect& r : plan.regions) gray(r).copyTo(buffer(r));
  c.guided = guide.detect(detector, buffer, plan, [&](const cv::Rect& r) { gray(r).copyTo(buffer(r)); });
  for (const TagDetection& w : c.whole) {
    const TagDetection* g = nullptr;
    for (const TagDetection& t : c.guided)
      if (t.id == w.id && t.family == w.family) g = &t;
    if (!g) {
      ++c.missing;
      continue;
    }
    for (int k = 0; k < 4; ++k) c.worst_px = std::max(c.worst_px, cv::norm(g->corners[k] - w.corners[k]));
  }
  return c;
}

// Seeded views of the board: 1280x720, half of them through a barrel lens, 25-90 cm away,
// tilted up to ~55 degrees, blur 0.5-1.2 px, noise 2 grey levels.
TEST(TagGuide, GuidedCornersAreTheFullScansOnRenderedFrames) {
  std::string error;
  auto detector = AprilTagDetector::create({}, &error);
  ASSERT_TRUE(detector) << error;
  const testing::TagBoard board;
  const cv::Size size(1280, 720);
  double worst = 0;
  int tags = 0;
  for (int seed = 1; seed <= 24; ++seed) {
    std::mt19937 rng(static_cast<unsigned>(seed));
    std::uniform_real_distribution<double> u(0, 1);
    Camera camera;
    camera.fx = camera.fy = 1000;
    camera.cx = 639.5, camera.cy = 359.5;
    if (seed % 2) camera.dist = {-0.25, 0.08, 0, 0, 0};
    const double distance = 0.25 + 0.65 * u(rng);
    const double tilt = 0.95 * u(rng), azimuth = 6.283 * u(rng);
    const Vec3 eye(distance * std::sin(tilt) * std::cos(azimuth),
                   distance * std::sin(tilt) * std::sin(azimuth), distance * std::cos(tilt));
    const Vec3 aim(0.04 * (u(rng) - 0.5), 0.04 * (u(rng) - 0.5), 0);
    const Pose cam_from_board = synthetic::look_at(eye, aim);
    const cv::Mat bgr = testing::render_board(board, camera, cam_from_board, size, rng,
                                              0.5 + 0.7 * u(rng), 2.0);
    cv::Mat gray;
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    const Compared c = compare(*detector, gray);
    EXPECT_GE(c.whole.size(), 1u) << "seed " << seed;
    EXPECT_EQ(c.missing, 0) << "seed " << seed;
    EXPECT_EQ(c.guided.size(), c.whole.size()) << "seed " << seed;
    EXPECT_LE(c.worst_px, kSameCornerPx) << "seed " << seed;
    worst = std::max(worst, c.worst_px);
    tags += static_cast<int>(c.whole.size());
  }
  EXPECT_GE(tags, 80);
  RecordProperty("worst_corner_px", std::to_string(worst));
}

// ViSP's real AprilTag photo (visp-images-data), and the bundled sample's frames are covered by
// GuidedDetectionFindsWhatTheFullScanFinds.
TEST(TagGuide, GuidedCornersAreTheFullScansOnARealPhoto) {
  const std::string path = "/usr/share/visp-images-data/ViSP-images/AprilTag/AprilTag.pgm";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "visp-images-data not installed";
  const cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(gray.empty());
  std::string error;
  for (const float decimate : {1.0f, 2.0f}) {
    AprilTagOptions options;
    options.quad_decimate = decimate;
    auto detector = AprilTagDetector::create(options, &error);
    ASSERT_TRUE(detector) << error;
    const Compared c = compare(*detector, gray);
    ASSERT_GE(c.whole.size(), 1u);
    EXPECT_EQ(c.missing, 0) << "decimate " << decimate;
    EXPECT_LE(c.worst_px, kSameCornerPx) << "decimate " << decimate;
  }
}

// A region that cuts a tag (a prediction off after a jerk of the camera): libapriltag may fit a
// quad to what is left of it, pixels off; the tag is searched again around what was found, and
// its corners are the whole-frame scan's.
TEST(TagGuide, ATagCutByItsRegionIsSearchedAgain) {
  std::string error;
  auto detector = AprilTagDetector::create({}, &error);
  ASSERT_TRUE(detector) << error;
  const testing::TagBoard board;
  Camera camera;
  camera.fx = camera.fy = 1000;
  camera.cx = 639.5, camera.cy = 359.5;
  std::mt19937 rng(9);
  const cv::Mat bgr = testing::render_board(board, camera, synthetic::look_at(Vec3(0.03, -0.1, 0.4), Vec3(0, 0, 0)),
                                            {1280, 720}, rng);
  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  const auto whole = detector->detect(gray);
  ASSERT_EQ(whole.size(), 4u);
  TagGuide guide({}, gray.size(), 2, 2);
  int searched_again = 0;
  double worst_cut = 0;  // the corners found in the cut region alone
  for (const TagDetection& w : whole) {
    // A region whose right edge runs 1 px inside the tag's rightmost corner (its white border
    // and a sliver of the black one cut off), its own margin on the other three sides.
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
    for (const auto& p : w.corners)
      x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
    const int left = static_cast<int>(x0 - 40) / 16 * 16, top = static_cast<int>(y0 - 40) / 16 * 16;
    DetectionPlan plan;
    plan.full = false;
    plan.regions = {cv::Rect(left, top, static_cast<int>(x1 - 1) - left,
                             static_cast<int>(y1 + 40) - top)};
    plan.decimate = {2};
    const auto cut_only = detector->detect(gray, plan.regions, plan.decimate);
    int prepared = 0;
    const auto found = guide.detect(*detector, gray, plan, [&](const cv::Rect&) { ++prepared; });
    const TagDetection* g = nullptr;
    for (const auto& t : found)
      if (t.id == w.id) g = &t;
    ASSERT_TRUE(g) << "tag " << w.id;
    for (int k = 0; k < 4; ++k) EXPECT_LE(cv::norm(g->corners[k] - w.corners[k]), kSameCornerPx) << "tag " << w.id;
    searched_again += prepared > 0;
    for (const auto& t : cut_only)
      if (t.id == w.id)
        for (int k = 0; k < 4; ++k) worst_cut = std::max(worst_cut, cv::norm(t.corners[k] - w.corners[k]));
  }
  EXPECT_EQ(searched_again, 4);
  RecordProperty("worst_corner_px_cut_region", std::to_string(worst_cut));
  std::printf("worst corner in the cut regions alone: %.3f px\n", worst_cut);
}

// The board seen with tag 1 behind an occluder that slides away: from frame 6 tag 1 is whole
// in view, and the guided plan of that frame (made from frame 4, where tag 1 was hidden)
// searches where the board's pose puts it, so it is found there and then; the full scans are
// scheduled every 100 frames only.
TEST(TagGuide, ATagComingOutFromBehindAnOccluderIsFoundInItsFirstFrameInView) {
  std::string error;
  auto detector = AprilTagDetector::create({}, &error);
  ASSERT_TRUE(detector) << error;
  const testing::TagBoard board;
  const std::vector<TargetModel> targets = {testing::TagBoard::model()};
  Camera camera;
  camera.fx = camera.fy = 1000;
  camera.cx = 639.5, camera.cy = 359.5;
  camera.dist = {-0.2, 0.05, 0, 0, 0};
  const cv::Size size(1280, 720);
  const testing::Lens lens(camera, size);
  TagGuideOptions options;
  options.full_scan_every = 100;
  TagGuide guide(options, size, 2, 2);
  guide.set_predictor([&](const std::vector<TagDetection>& found) {
    return predict_tag_quads(targets, camera, found);
  });
  TagGuide old(options, size, 2, 2);  // no predictor: the tags detected only
  std::mt19937 rng(5);
  bool predicted_checked = false;
  for (long f = 0; f < 10; ++f) {
    const Pose cam_from_board = synthetic::look_at(
        Vec3(0.05 + 0.004 * static_cast<double>(f), -0.12, 0.42), Vec3(0, 0, 0));
    // The occluder's left edge, in front of the board (1 cm above it): right of tag 1's white
    // border (x 0.04 + 0.03125) from frame 6 on.
    testing::Occluder occluder;
    const double left = f < 6 ? 0.02 : 0.08;
    occluder.polygons = {{Vec3(left, 0.0, 0.01), Vec3(0.3, 0.0, 0.01), Vec3(0.3, 0.2, 0.01),
                          Vec3(left, 0.2, 0.01)}};
    const cv::Mat bgr = testing::render_board(board, camera, cam_from_board, size, rng, 0.7, 2.0,
                                              &occluder, &lens);
    cv::Mat gray;
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    const auto whole = detector->detect(gray);
    ASSERT_EQ(whole.size(), f < 6 ? 3u : 4u) << "frame " << f;
    for (TagGuide* g : {&guide, &old}) {
      const DetectionPlan plan = g->plan(f);
      const auto found = plan.full ? whole : g->detect(*detector, gray, plan);
      g->record(f, plan, found);
      if (f >= 2) {
        EXPECT_FALSE(plan.full) << "frame " << f;
      }
      if (f == 6) {
        const bool has1 = std::any_of(found.begin(), found.end(),
                                      [](const TagDetection& t) { return t.id == 1; });
        EXPECT_EQ(has1, g == &guide) << (g == &guide ? "from the pose" : "from the detections");
      }
      if (g == &guide && f >= 6) {
        EXPECT_EQ(found.size(), 4u) << "frame " << f;
      }
    }
    // The hidden tag's predicted quad against its true projection.
    if (f == 4) {
      const auto predicted = predict_tag_quads(targets, camera, whole);
      for (const PredictedTag& p : predicted) {
        if (p.id != 1) continue;
        EXPECT_FALSE(p.detected);
        for (int k = 0; k < 4; ++k) {
          const Vec3 x = cam_from_board * (targets[0].tags[1].target_from_tag *
                                           tag_corner(testing::TagBoard::kTagSize, k));
          const Vec2 truth = camera.project(x);
          EXPECT_LT(cv::norm(p.quad[static_cast<size_t>(k)] - cv::Point2d(truth.x(), truth.y())), 1.0);
        }
        predicted_checked = true;
      }
    }
  }
  EXPECT_TRUE(predicted_checked);
}

}  // namespace
}  // namespace artrack::detect
