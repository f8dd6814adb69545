// Moving edges (detect/edges.hpp): sub-pixel lines from a predicted edge, the polarity, and the
// choice of the line most samples support over the strongest step.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "artrack/detect/edges.hpp"

namespace {

using artrack::detect::EdgeImage;
using artrack::detect::EdgeObservation;
using artrack::detect::EdgeSearchOptions;

// Distance of point p to the infinite line through a and b.
double distance_to_line(cv::Point2d p, cv::Point2d a, cv::Point2d b) {
  const cv::Point2d d = b - a;
  return std::abs(d.x * (p.y - a.y) - d.y * (p.x - a.x)) / std::hypot(d.x, d.y);
}

// An image whose intensity steps across the line y = y0 + slope x (exactly, by area coverage
// of each pixel, sampled 8x8), blurred like a lens, with noise.
cv::Mat step_image(double y0, double slope, double low, double high, unsigned seed) {
  cv::Mat image(240, 320, CV_32F);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      int above = 0;
      for (int sy = 0; sy < 8; ++sy)
        for (int sx = 0; sx < 8; ++sx) {
          const double px = x - 0.5 + (sx + 0.5) / 8, py = y - 0.5 + (sy + 0.5) / 8;
          above += py < y0 + slope * px;
        }
      image.at<float>(y, x) = static_cast<float>(low + (high - low) * above / 64.0);
    }
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.2);
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0, 2);
  for (auto it = image.begin<float>(); it != image.end<float>(); ++it) *it += noise(rng);
  cv::Mat out;
  image.convertTo(out, CV_8U);
  return out;
}

// Seeded trials: the true edge y = y0 + 0.1 x, searched from a prediction 4 px off and 2
// degrees turned; the fitted line lies within kLinePx of the truth at both ends.
TEST(Edges, FitsTheEdgeToSubPixelFromAnOffPrediction) {
  constexpr double kLinePx = 0.1;  // measured: worst 0.040 px over these trials (noise 2 grey)
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const double y0 = 100 + 3.3 * seed, slope = 0.1;
    const cv::Mat gray = step_image(y0, slope, 60, 180, seed);
    const EdgeImage image(gray);
    const cv::Point2d a(60, y0 + slope * 60 + 4), b(260, y0 + slope * 260 - 3);
    const EdgeObservation o = image.search(a, b, EdgeSearchOptions{});
    ASSERT_TRUE(o.found) << seed;
    const cv::Point2d ta(60, y0 + slope * 60), tb(260, y0 + slope * 260);
    EXPECT_LT(distance_to_line(o.a, ta, tb), kLinePx) << seed;
    EXPECT_LT(distance_to_line(o.b, ta, tb), kLinePx) << seed;
    EXPECT_GE(o.inliers, o.samples * 9 / 10);
    // Brighter above the line (-y); a -> b runs towards +x, so its normal n = (-u.y, u.x)
    // points to +y, the darker side: polarity -1.
    EXPECT_EQ(o.polarity, -1);
  }
}

TEST(Edges, HonoursTheRequestedPolarityAndTheSearchRange) {
  const cv::Mat gray = step_image(120, 0.0, 60, 180, 3);
  const EdgeImage image(gray);
  EdgeSearchOptions options;
  EXPECT_TRUE(image.search({40, 124}, {280, 124}, options, -1).found);
  EXPECT_FALSE(image.search({40, 124}, {280, 124}, options, +1).found);  // no dark-to-bright
  options.range_px = 3;
  EXPECT_FALSE(image.search({40, 126}, {280, 126}, options).found);  // 6 px away, 3 searched
  // Outside the image, or inside a region that was not smoothed: no samples, not found.
  EXPECT_FALSE(image.search({-100, 124}, {-20, 124}, options).found);
  const EdgeImage part(gray, cv::Rect(0, 0, 100, 100));
  EXPECT_FALSE(part.search({40, 124}, {280, 124}, EdgeSearchOptions{}).found);
}

// A long weak edge and, 5 px from it, a strong step that only a third of the samples see (a
// texture patch): the line through most samples is the weak edge, although the strong step is
// the largest gradient where it exists.
TEST(Edges, PrefersTheLineMostSamplesSupportOverTheStrongestStep) {
  cv::Mat image(240, 320, CV_32F, cv::Scalar(100));
  image(cv::Rect(0, 120, 320, 120)).setTo(130);   // weak edge at y = 120 (30 grey levels)
  image(cv::Rect(100, 125, 100, 115)).setTo(250);  // strong step at y = 125, x 100-200
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
  cv::Mat gray;
  image.convertTo(gray, CV_8U);
  const EdgeImage edges(gray);
  const EdgeObservation o = edges.search({20, 122}, {300, 122}, EdgeSearchOptions{});
  ASSERT_TRUE(o.found);
  EXPECT_NEAR((o.a.y + o.b.y) / 2, 119.5, 0.3);  // the step between rows 119 and 120
}

// Parallel steps beside an observed edge (the tracker's rival check): a plate edge 5 px below
// the object's edge is found at that offset, on that side, to within kOffsetPx; a lone edge has
// none.
TEST(Edges, FindsAParallelStepBesideAnEdgeAndNoneBesideALoneOne) {
  constexpr double kOffsetPx = 0.7;
  cv::Mat image(240, 320, CV_32F, cv::Scalar(200));
  image(cv::Rect(0, 0, 320, 120)).setTo(130);     // the object, above y = 120
  image(cv::Rect(0, 120, 320, 5)).setTo(70);      // a dark plate strip 5 px high
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
  cv::Mat gray;
  image.convertTo(gray, CV_8U);
  const EdgeImage edges(gray);
  EdgeSearchOptions options;
  const EdgeObservation o = edges.search({20, 121}, {300, 121}, options);
  ASSERT_TRUE(o.found);
  const auto steps = edges.parallel_steps(o, 2.0, 7.0, 0.6, options);
  ASSERT_EQ(steps.size(), 1u);
  // The other step lies 5 px from the found one, on the side away from it along +y or -y.
  const double found_y = (o.a.y + o.b.y) / 2;
  const double other_y = found_y + steps[0] * ((o.b.x > o.a.x) ? 1.0 : -1.0);
  EXPECT_TRUE(std::abs(other_y - 119.5) < kOffsetPx || std::abs(other_y - 124.5) < kOffsetPx)
      << "found at " << found_y << ", other at " << other_y;
  EXPECT_GT(std::abs(steps[0]), 4.0);
  const cv::Mat lone = step_image(120, 0.0, 60, 180, 5);
  const EdgeImage lone_edges(lone);
  const EdgeObservation l = lone_edges.search({20, 121}, {300, 121}, options);
  ASSERT_TRUE(l.found);
  EXPECT_TRUE(lone_edges.parallel_steps(l, 2.0, 7.0, 0.6, options).empty());
}

// Multiple hypotheses: the object's edge 3 px from the prediction and a background edge 6 px
// the other side of it, twice as strong and as long (a crossing print, a table's rim). The
// best-supported line is the background's; with `nearest` the object's, to kNearPx, over seeded
// noise and offsets (either side, so that the choice is by distance, not by side or polarity).
TEST(Edges, TheNearestOfSeveralLinesIsTheObjectsWhereTheStrongestIsNot) {
  constexpr double kNearPx = 0.2;  // the fit of a 1.0-sigma step under noise 2 (cf. 0.04 above)
  for (unsigned seed = 1; seed <= 8; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> offset(2.5, 3.5);
    const double side = seed % 2 ? 1.0 : -1.0;
    const double object_y = 120, background_y = object_y - side * 6;
    const double predicted_y = object_y + side * offset(rng);
    cv::Mat image(240, 320, CV_32F, cv::Scalar(100));
    // The object below (or above) its edge 40 grey levels brighter; the background's step 80.
    for (int y = 0; y < image.rows; ++y) {
      const bool object_side = side > 0 ? y >= object_y : y < object_y;
      const bool beyond_background = side > 0 ? y < background_y : y >= background_y;
      float v = object_side ? 140.f : 100.f;
      if (beyond_background) v = 20.f;
      image.row(y).setTo(v);
    }
    cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
    std::normal_distribution<float> noise(0, 2);
    for (auto it = image.begin<float>(); it != image.end<float>(); ++it) *it += noise(rng);
    cv::Mat gray;
    image.convertTo(gray, CV_8U);
    const EdgeImage edges(gray);
    EdgeSearchOptions options;
    options.range_px = 14;
    const cv::Point2d a(20, predicted_y), b(300, predicted_y);
    const EdgeObservation strongest = edges.search(a, b, options);
    ASSERT_TRUE(strongest.found) << seed;
    options.nearest = true;
    options.max_lines = 4;
    const EdgeObservation nearest = edges.search(a, b, options);
    ASSERT_TRUE(nearest.found) << seed;
    const double edge_y = object_y - 0.5;  // the step between rows object_y - 1 and object_y
    const double background_edge_y = background_y - 0.5;
    EXPECT_NEAR((nearest.a.y + nearest.b.y) / 2, edge_y, kNearPx) << seed;
    EXPECT_NEAR((strongest.a.y + strongest.b.y) / 2, background_edge_y, kNearPx)
        << seed << ": the test needs the background to be the best-supported line";
    EXPECT_EQ(nearest.samples, strongest.samples);
  }
}

TEST(Edges, OptionsAreChecked) {
  EdgeSearchOptions o;
  EXPECT_TRUE(o.is_valid());
  o.end_margin = 0.5;
  EXPECT_FALSE(o.is_valid());
  o = {};
  o.range_px = 0;
  std::string why;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_EQ(why, "range_px must be > 0 (got 0)");
  o = {};
  o.max_lines = 0;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_EQ(why, "max_lines must be in [1, 8] (got 0)");
}

}  // namespace
