// Guided tag detection (detect/tag_guide.hpp): the plan follows the tags, scans whole on its
// schedule and after a miss, and finds in regions what the whole-frame scan finds.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/tag_guide.hpp"

namespace artrack::detect {
namespace {

const std::string kData = ARTRACK_DATA_DIR;

TagDetection tag_at(int id, cv::Point2d centre, double side) {
  TagDetection t;
  t.family = "tag36h11";
  t.id = id;
  const double h = side / 2;
  t.corners = {centre + cv::Point2d(-h, h), centre + cv::Point2d(h, h), centre + cv::Point2d(h, -h),
               centre + cv::Point2d(-h, -h)};
  return t;
}

bool covers(const std::vector<cv::Rect>& regions, const std::array<cv::Point2d, 4>& quad) {
  for (const auto& r : regions) {
    bool all = true;
    for (const auto& p : quad) all = all && r.contains(cv::Point(static_cast<int>(p.x), static_cast<int>(p.y)));
    if (all) return true;
  }
  return false;
}

TEST(TagGuide, PlansFollowTheTagsAndScanWholeOnSchedule) {
  TagGuideOptions options;
  options.full_scan_every = 10;
  const cv::Size frame(1280, 720);
  TagGuide guide(options, frame, /*lag=*/2);
  // A tag moving 6 px a frame to the right: plans from frames f - 2 and f - 4.
  auto at = [](long f) { return tag_at(3, {200.0 + 6.0 * static_cast<double>(f), 300}, 60); };
  for (long f = 0; f < 10; ++f) {
    const DetectionPlan plan = guide.plan(f);
    EXPECT_EQ(plan.full, f < 2) << f;  // no record two frames back yet (and frame 0: every 10th)
    if (!plan.full) {
      EXPECT_TRUE(covers(plan.regions, at(f).corners)) << f;
      double area = 0;
      for (const auto& r : plan.regions) area += r.area();
      EXPECT_LT(area, 0.05 * frame.area()) << "a few percent of the frame";
      ASSERT_EQ(plan.expected.size(), 1u);
    }
    guide.record(f, plan, {at(f)});
  }
  EXPECT_TRUE(guide.plan(10).full) << "every 10th frame whole";
  guide.record(10, {}, {at(10)});
  // Frame 11 misses the tag it expected: frame 13 (planned from 11) scans whole.
  DetectionPlan p11 = guide.plan(11);
  ASSERT_FALSE(p11.full);
  guide.record(11, p11, {});
  DetectionPlan p12 = guide.plan(12);
  EXPECT_FALSE(p12.full);
  guide.record(12, p12, {at(12)});
  EXPECT_TRUE(guide.plan(13).full) << "a missed tag sends the frame after next to a full scan";
  // An undecodable frame: the frame planned from it scans whole.
  guide.skip(13);
  EXPECT_TRUE(guide.plan(15).full);
  // A tag leaving the image is searched where it still is, but not expected.
  TagGuide edge(options, frame, 2);
  edge.record(0, {}, {tag_at(1, {1250, 300}, 60)});
  const DetectionPlan p2 = edge.plan(2);
  ASSERT_FALSE(p2.full);
  EXPECT_TRUE(p2.expected.empty());
  EXPECT_LE(p2.regions[0].br().x, frame.width);
  // Disabled: always whole.
  options.enabled = false;
  TagGuide off(options, frame, 2);
  off.record(0, {}, {at(0)});
  EXPECT_TRUE(off.plan(2).full);
  EXPECT_EQ(guide.guided_frames() + guide.full_scans(), 15);
}

TEST(TagGuide, RegionsMergeUntilDisjoint) {
  const auto merged = TagGuide::merge({{0, 0, 10, 10}, {5, 5, 10, 10}, {100, 100, 5, 5},
                                       {15, 15, 4, 4}, {200, 0, 0, 10}});
  ASSERT_EQ(merged.size(), 2u);
  EXPECT_EQ(merged[0], cv::Rect(0, 0, 19, 19));
  EXPECT_EQ(merged[1], cv::Rect(100, 100, 5, 5));
  const cv::Rect r = TagGuide::region_around(
      {cv::Point2d(40, 40), cv::Point2d(60, 40), cv::Point2d(60, 60), cv::Point2d(40, 60)}, 10,
      {640, 480});
  EXPECT_EQ(r.x % 16, 0);
  EXPECT_EQ(r.y % 16, 0);
  EXPECT_TRUE(r.contains({30, 30}) && r.contains({70, 70}));
}

// On the bundled sample (the board moving along its whole path): guided detection, planned
// two frames back as in the pipeline, finds every tag the whole-frame scan finds, at the same
// corners (kSameCornerPx, as in guided_corners_test.cpp), in a small share of the frame.
TEST(TagGuide, GuidedDetectionFindsWhatTheFullScanFinds) {
  constexpr double kSameCornerPx = 0.01;
  cv::VideoCapture video(kData + "/sample/sample.mp4", cv::CAP_FFMPEG);
  ASSERT_TRUE(video.isOpened());
  std::string error;
  auto detector = AprilTagDetector::create({}, &error);
  ASSERT_TRUE(detector) << error;
  TagGuide guide({}, {640, 480}, 2);
  cv::Mat frame, gray;
  long f = 0, worst_missing = 0;
  double guided = 0;
  double worst = 0, share = 0;
  while (video.read(frame)) {
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    const auto whole = detector->detect(gray);
    const DetectionPlan plan = guide.plan(f);
    const auto found = guide.detect(*detector, gray, plan);
    guide.record(f, plan, found);
    if (!plan.full) {
      ++guided;
      for (const auto& r : plan.regions) share += static_cast<double>(r.area()) / (640 * 480);
      long missing = 0;
      for (const auto& w : whole) {
        const TagDetection* g = nullptr;
        for (const auto& t : found)
          if (t.id == w.id) g = &t;
        if (!g) {
          ++missing;
          continue;
        }
        for (int k = 0; k < 4; ++k) worst = std::max(worst, cv::norm(g->corners[k] - w.corners[k]));
      }
      worst_missing = std::max(worst_missing, missing);
      EXPECT_EQ(found.size(), whole.size()) << "frame " << f;
    }
    ++f;
  }
  EXPECT_EQ(f, 300);
  EXPECT_GE(guided, 250) << "most frames guided (a full scan every 10th)";
  EXPECT_EQ(worst_missing, 0);
  EXPECT_LT(worst, kSameCornerPx);
  EXPECT_LT(share / guided, 0.5);
  RecordProperty("mean_region_share", std::to_string(share / guided));
}

// A tag that enters the frame is found within full_scan_every frames; one that moves fast
// (12 px a frame, accelerating) stays found in its regions.
TEST(TagGuide, AnEnteringTagIsFoundWithinKFrames) {
  const auto tag = tag_image("tag36h11", 5);
  const auto other = tag_image("tag36h11", 9);
  ASSERT_TRUE(tag && other);
  cv::Mat big, big2;
  cv::resize(tag->cells, big, cv::Size(80, 80), 0, 0, cv::INTER_NEAREST);
  cv::resize(other->cells, big2, cv::Size(80, 80), 0, 0, cv::INTER_NEAREST);
  std::string error;
  auto detector = AprilTagDetector::create({}, &error);
  TagGuideOptions options;
  options.full_scan_every = 10;
  TagGuide guide(options, {1280, 720}, 2);
  long first_seen = -1;
  for (long f = 0; f < 40; ++f) {
    cv::Mat image(720, 1280, CV_8UC1, cv::Scalar(128));
    const int x = static_cast<int>(100.0 + 12.0 * static_cast<double>(f) + 0.2 * static_cast<double>(f * f));
    big.copyTo(image(cv::Rect(x, 300, 80, 80)));
    if (f >= 13) big2.copyTo(image(cv::Rect(900, 100, 80, 80)));  // enters at frame 13
    cv::GaussianBlur(image, image, cv::Size(0, 0), 0.8);
    const DetectionPlan plan = guide.plan(f);
    const auto found = plan.full ? detector->detect(image) : detector->detect(image, plan.regions);
    guide.record(f, plan, found);
    bool moving = false, entered = false;
    for (const auto& t : found) moving = moving || t.id == 5, entered = entered || t.id == 9;
    EXPECT_TRUE(moving) << "frame " << f;
    if (entered && first_seen < 0) first_seen = f;
  }
  EXPECT_GE(first_seen, 13);
  EXPECT_LE(first_seen, 13 + options.full_scan_every);
  EXPECT_GT(guide.guided_frames(), 25);
}

}  // namespace
}  // namespace artrack::detect
