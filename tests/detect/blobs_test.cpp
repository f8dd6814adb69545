// The dot detector (detect_blob_details): rendered dots of known centres (anti-aliased discs and
// ellipses, Gaussian blur, noise, a gradient background, a large bright rectangle beside them),
// pure noise, and ViSP's mire-2 sequence (real lighting and clutter).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "artrack/detect/blobs.hpp"

namespace artrack::detect {
namespace {

struct Dot {
  cv::Point2d centre;
  double major = 0, minor = 0, angle = 0;  // semi-axes (px), radians
  double contrast = 0;                     // grey levels above (bright) or below the background
  double peak = 0;                         // the contrast at the centre after the blur
};

struct Scene {
  cv::Mat gray;
  std::vector<Dot> dots;
  cv::Rect rect;  // the large bright (dark for dark dots) area
};

// Adds `amplitude` times the area of each pixel covered by the ellipse (8 x 8 samples a pixel).
void draw_ellipse(cv::Mat& image, const Dot& d, double amplitude) {
  const double ca = std::cos(d.angle), sa = std::sin(d.angle);
  const int r = static_cast<int>(std::ceil(d.major)) + 1;
  constexpr int kSub = 8;
  for (int y = static_cast<int>(d.centre.y) - r; y <= static_cast<int>(d.centre.y) + r + 1; ++y)
    for (int x = static_cast<int>(d.centre.x) - r; x <= static_cast<int>(d.centre.x) + r + 1; ++x) {
      if (x < 0 || y < 0 || x >= image.cols || y >= image.rows) continue;
      int in = 0;
      for (int j = 0; j < kSub; ++j)
        for (int i = 0; i < kSub; ++i) {
          // Pixel (x, y) covers [x - 0.5, x + 0.5]: pixel centres at integer coordinates.
          const double dx = x - 0.5 + (i + 0.5) / kSub - d.centre.x;
          const double dy = y - 0.5 + (j + 0.5) / kSub - d.centre.y;
          const double u = dx * ca + dy * sa, w = -dx * sa + dy * ca;
          in += (u * u) / (d.major * d.major) + (w * w) / (d.minor * d.minor) <= 1;
        }
      image.at<float>(y, x) += static_cast<float>(amplitude * in / (kSub * kSub));
    }
}

// 640 x 480: a background ramp, a 200 x 160 rectangle 140 grey levels off it, dots scattered
// over a grid of cells (not on the rectangle) and dots just beside the rectangle's edges; blur
// and noise of the given sigmas. bright == false: the same scene's negative.
Scene render(uint32_t seed, double blur, double noise, bool bright) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  Scene s;
  s.rect = cv::Rect(230, 150, 200, 160);
  cv::Mat image(480, 640, CV_32F, cv::Scalar(0));
  image(s.rect).setTo(140);
  auto random_dot = [&](cv::Point2d c) {
    Dot d;
    d.centre = c;
    d.major = 2 + 13 * unit(rng) * unit(rng);  // 2..15 px, more small ones than large
    d.minor = std::max(1.5, d.major * (0.3 + 0.7 * unit(rng)));
    d.angle = CV_PI * unit(rng);
    d.contrast = 60 + 100 * unit(rng);
    return d;
  };
  for (int cy = 0; cy < 6; ++cy)
    for (int cx = 0; cx < 8; ++cx) {
      const cv::Rect cell(cx * 80, cy * 80, 80, 80);
      if ((cell & cv::Rect(s.rect.x - 40, s.rect.y - 40, s.rect.width + 80, s.rect.height + 80))
              .area() > 0)
        continue;
      Dot d = random_dot({0, 0});
      const double margin = d.major + 8;
      d.centre = {cell.x + margin + (80 - 2 * margin) * unit(rng),
                  cell.y + margin + (80 - 2 * margin) * unit(rng)};
      if (80 - 2 * margin < 0) d.centre = {cell.x + 40.0 + unit(rng), cell.y + 40.0 + unit(rng)};
      s.dots.push_back(d);
    }
  // Beside the rectangle: the dot's edge 4..8 px from it, plus three times the blur (closer, the
// rectangle's blurred edge runs into the dot's ring of background), along each side.
  for (int side = 0; side < 4; ++side)
    for (int k = 0; k < 2; ++k) {
      Dot d = random_dot({0, 0});
      d.major = std::min(d.major, 8.0);
      d.minor = std::min(d.minor, d.major);
      const double gap = d.major + 4 + 3 * blur + 4 * unit(rng);
      const double along = 0.15 + 0.4 * k + 0.25 * unit(rng);
      const cv::Rect& r = s.rect;
      if (side == 0) d.centre = {r.x + along * r.width, r.y - gap};
      if (side == 1) d.centre = {r.x + along * r.width, r.y + r.height - 1 + gap};
      if (side == 2) d.centre = {r.x - gap, r.y + along * r.height};
      if (side == 3) d.centre = {r.x + r.width - 1 + gap, r.y + along * r.height};
      s.dots.push_back(d);
    }
  for (Dot& d : s.dots) {
    draw_ellipse(image, d, d.contrast);
    // Its peak after the blur, alone.
    const int r = static_cast<int>(std::ceil(d.major)) + 12;
    cv::Mat alone(2 * r + 1, 2 * r + 1, CV_32F, cv::Scalar(0));
    Dot centred = d;
    centred.centre = {r + d.centre.x - std::floor(d.centre.x), r + d.centre.y - std::floor(d.centre.y)};
    draw_ellipse(alone, centred, d.contrast);
    if (blur > 0) cv::GaussianBlur(alone, alone, cv::Size(0, 0), blur);
    double peak = 0;
    cv::minMaxLoc(alone, nullptr, &peak);
    d.peak = peak;
  }
  if (blur > 0) cv::GaussianBlur(image, image, cv::Size(0, 0), blur);
  // The ramp after the blur (blurring a plane leaves it as it is, away from the borders).
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) image.at<float>(y, x) += static_cast<float>(30 + 0.08 * x + 0.05 * y);
  cv::Mat n(image.size(), CV_32F);
  cv::theRNG().state = seed;
  cv::randn(n, 0, noise);
  image += n;
  if (!bright) image = 255 - image;
  image.convertTo(s.gray, CV_8U);  // rounds and saturates
  return s;
}

struct Match {
  int missed = 0;           // dots without a blob within 1.5 px
  int stray = 0;            // blobs more than 3 px from every dot
  int on_rect = 0;          // blobs inside the rectangle
  double max_error = 0;     // px, over the dots with minor >= 3 px
  double sum_sq3 = 0;       // over the same dots
  int counted3 = 0;
  double max_error_all = 0; // px, over all found dots
  double sum_sq = 0;
  int counted = 0;
  std::string report;  // the missed dots and stray blobs
};

// Dots required to be found: peak contrast after the blur at least this many noise sigmas. The
// detector asks for 5 (BlobOptions::min_contrast) on the mean of the 3 x 3 pixels at the centre,
// which for a small blurred dot is ~0.9 of its peak, less the noise of that mean (sigma / 3): 7
// leaves that margin. Small dots under a wide blur fall below it (a 2 px disc of contrast 60
// blurred by 2.5 px peaks at ~16 grey levels) and are not counted, found or not.
constexpr double kRequiredPeakSnr = 7;

Match match(const Scene& s, const std::vector<Blob>& found, double noise) {
  Match m;
  for (const Dot& d : s.dots) {
    if (d.peak < kRequiredPeakSnr * noise) continue;
    double nearest = 1e9;
    for (const Blob& b : found) nearest = std::min(nearest, cv::norm(b.centre - d.centre));
    if (nearest > 1.5) {
      ++m.missed;
      m.report += "missed dot at " + std::to_string(d.centre.x) + "," + std::to_string(d.centre.y) +
                  " axes " + std::to_string(d.major) + "," + std::to_string(d.minor) +
                  " contrast " + std::to_string(d.contrast) + " peak " + std::to_string(d.peak) + " (nearest blob " +
                  std::to_string(nearest) + " px)\n";
      continue;
    }
    m.max_error_all = std::max(m.max_error_all, nearest);
    if (nearest > 0.25 || (d.minor >= 3 && nearest > 0.08))
      m.report += "error " + std::to_string(nearest) + " at dot " + std::to_string(d.centre.x) +
                  "," + std::to_string(d.centre.y) + " axes " + std::to_string(d.major) + "," + std::to_string(d.angle) + "," +
                  std::to_string(d.minor) + " peak " + std::to_string(d.peak) + "\n";
    if (d.minor >= 3) {
      m.max_error = std::max(m.max_error, nearest);
      m.sum_sq3 += nearest * nearest;
      ++m.counted3;
    }
    m.sum_sq += nearest * nearest;
    ++m.counted;
  }
  for (const Blob& b : found) {
    double nearest = 1e9;
    for (const Dot& d : s.dots) nearest = std::min(nearest, cv::norm(b.centre - d.centre));
    if (nearest > 3) {
      ++m.stray;
      m.report += "stray blob at " + std::to_string(b.centre.x) + "," + std::to_string(b.centre.y) +
                  " area " + std::to_string(b.area) + " contrast " + std::to_string(b.contrast) +
                  " noise " + std::to_string(b.noise) + "\n";
    }
    if (s.rect.contains(cv::Point(static_cast<int>(std::lround(b.centre.x)),
                                  static_cast<int>(std::lround(b.centre.y)))))
      ++m.on_rect;
  }
  return m;
}

// Centroid tolerances (px), measured over seeds 21, 22 and checked on 101..105. At noise sigma
// <= 4, for dots whose minor semi-axis is >= 3 px: the RMS error at any blur, and the largest at
// blur <= 1.5 px and at 2.5 px (noise-limited: a dot of contrast 60 and axes 12 x 4.6 px at
// sigma 4, blur 0.8, measures a bias of 0.02 px and a spread of 0.04 px over 30 noise draws;
// a wider blur spreads the same signal over more noisy pixels). For every required dot at any
// noise of the test (2..8 grey levels, contrast 60..160, down to 1.5 px semi-axes).
constexpr double kCentroidRms = 0.1;
constexpr double kCentroidTolerance = 0.15;
constexpr double kCentroidToleranceBlurred = 0.3;
constexpr double kCentroidToleranceAll = 0.5;

TEST(Blobs, RenderedDotsAreAllFoundWithSubPixelCentroids) {
  for (bool bright : {true, false})
    for (double noise : {2.0, 4.0, 8.0})
      for (double blur : {0.8, 1.5, 2.5})
        for (uint32_t seed : {21u, 22u}) {
          const Scene s = render(seed, blur, noise, bright);
          BlobOptions options;
          options.bright = bright;
          const auto found = detect_blob_details(s.gray, options);
          const Match m = match(s, found, noise);
          const std::string what = std::string(bright ? "bright" : "dark") +
                                   " noise " + std::to_string(noise) + " blur " +
                                   std::to_string(blur) + " seed " + std::to_string(seed);
          EXPECT_EQ(m.missed, 0) << what << "\n" << m.report;
          EXPECT_EQ(m.on_rect, 0) << what;  // the large area is not a dot
          EXPECT_EQ(m.stray, 0) << what << "\n" << m.report;
          const double rms3 = std::sqrt(m.sum_sq3 / std::max(1, m.counted3));
          if (noise <= 4) {
            EXPECT_LT(rms3, kCentroidRms) << what;
            EXPECT_LT(m.max_error, blur <= 1.5 ? kCentroidTolerance : kCentroidToleranceBlurred)
                << what;
          }
          EXPECT_LT(m.max_error_all, kCentroidToleranceAll) << what;
          std::printf("%s: %zu dots (%d required), %zu blobs, rms %.3f px (all) %.3f (minor >= 3), max %.3f (minor >= 3) %.3f (all)\n%s",
                      what.c_str(), s.dots.size(), m.counted + m.missed, found.size(),
                      std::sqrt(m.sum_sq / std::max(1, m.counted)), rms3, m.max_error, m.max_error_all, m.report.c_str());
        }
}

// Pure noise (flat and a ramp) at 640 x 480: blobs found, over all images.
constexpr int kMaxFalsePositivesOnNoise = 2;  // over the 48 images below (none measured)

TEST(Blobs, FewFalsePositivesOnPureNoise) {
  int total = 0, images = 0;
  for (double noise : {2.0, 4.0, 8.0})
    for (bool ramp : {false, true})
      for (uint32_t seed : {31u, 32u, 33u, 34u}) {
        cv::Mat image(480, 640, CV_32F, cv::Scalar(100));
        if (ramp)
          for (int y = 0; y < image.rows; ++y)
            for (int x = 0; x < image.cols; ++x) image.at<float>(y, x) += static_cast<float>(0.1 * x - 0.05 * y);
        cv::Mat n(image.size(), CV_32F);
        cv::theRNG().state = seed;
        cv::randn(n, 0, noise);
        image += n;
        cv::Mat gray;
        image.convertTo(gray, CV_8U);
        for (bool bright : {true, false}) {
          BlobOptions options;
          options.bright = bright;
          total += static_cast<int>(detect_blob_details(gray, options).size());
          ++images;
        }
      }
  std::printf("false positives on %d noise images: %d\n", images, total);
  EXPECT_LE(total, kMaxFalsePositivesOnNoise);
}

// The noise estimate on a known noise, with and without a scene behind it.
TEST(Blobs, NoiseEstimateFollowsTheNoise) {
  for (double noise : {2.0, 4.0, 8.0}) {
    const Scene s = render(41, 1.5, noise, true);
    EXPECT_NEAR(estimate_noise_sigma(s.gray), noise, 0.15 * noise) << noise;
  }
}

// ViSP's mire-2 (Debian visp-images-data, GPL-2, read in place): a black plate with five white
// dots (four small at the corners of a rectangle, a large one near its centre) lying on a white
// box, with posters, a bus and a face around it, 501 frames of 384 x 288 as the plate is moved.
const std::string kMire = "/usr/share/visp-images-data/ViSP-images/mire-2/";

// The five dots in frame 1: found by eye on the frame displayed at twice its size, then refined
// to the centroid of the pixels above grey 128 around each (a one-off Python check).
const cv::Point2d kMireDots[5] = {
    {85.2, 178.8}, {215.4, 166.6}, {159.6, 212.8}, {93.1, 266.0}, {242.4, 248.0}};

TEST(Blobs, FindsTheFiveDotsOfMire2InEveryFrame) {
  if (!std::filesystem::exists(kMire + "image.0001.pgm"))
    GTEST_SKIP() << "visp-images-data not installed";
  cv::Point2d pos[5], vel(0, 0);  // vel: the large dot's last step
  for (int k = 0; k < 5; ++k) pos[k] = kMireDots[k];
  int all_found = 0, frames = 0;
  size_t min_blobs = 1000000, max_blobs = 0, sum_blobs = 0;
  for (int f = 1; f <= 501; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "image.%04d.pgm", f);
    const cv::Mat gray = cv::imread(kMire + name, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty()) << name;
    const auto found = detect_blobs(gray);
    ++frames;
    min_blobs = std::min(min_blobs, found.size());
    max_blobs = std::max(max_blobs, found.size());
    sum_blobs += found.size();
    auto nearest = [&](const cv::Point2d& predicted, double gate) {
      int which = -1;
      for (size_t i = 0; i < found.size(); ++i) {
        const double d = cv::norm(found[i] - predicted);
        if (d < gate) {
          gate = d;
          which = static_cast<int>(i);
        }
      }
      return which;
    };
    // The large dot first: the blob nearest to its constant-velocity prediction, within 20 px
    // (the plate moves up to ~10 px a frame, 8 px already from frame 1 to 2 where there is no
    // velocity yet, and jumps ~15 px from frame 200 to 201). The small ones then move with it:
    // the blob nearest to their last position moved by the large dot's step, within 6 px (the
    // dots lie 50 px apart or more; what the plate's rotation adds is a few pixels a frame).
    int here = 0;
    cv::Point2d step(0, 0);
    const int big = nearest(pos[2] + vel, 20);
    if (big >= 0) {
      step = found[big] - pos[2];
      vel = step;
      pos[2] = found[big];
      ++here;
    } else {
      ADD_FAILURE() << "frame " << f << ": the large dot not found near " << pos[2] + vel;
      vel = {0, 0};
    }
    for (int k : {0, 1, 3, 4}) {
      const int which = nearest(pos[k] + step, 6);
      if (which < 0) {
        ADD_FAILURE() << "frame " << f << ": dot " << k << " not found near " << pos[k] + step;
        continue;
      }
      ++here;
      pos[k] = found[which];
    }
    if (here == 5) ++all_found;
  }
  std::printf("mire-2: all five dots in %d of %d frames; blobs a frame: min %zu mean %.2f max %zu\n",
              all_found, frames, min_blobs, static_cast<double>(sum_blobs) / frames, max_blobs);
  EXPECT_EQ(all_found, 501);
}

// Time a frame (informative: printed, not asserted, as the machine is shared).
TEST(Blobs, ReportsTimePerFrame) {
  const Scene s = render(51, 1.5, 4, true);
  auto time_ms = [](const cv::Mat& gray, int runs) {
    detect_blobs(gray);  // the thread's buffers
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < runs; ++i) detect_blobs(gray);
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
               .count() / runs;
  };
  std::printf("640x480 rendered dots: %.2f ms a frame\n", time_ms(s.gray, 50));
  if (std::filesystem::exists(kMire + "image.0001.pgm")) {
    const cv::Mat mire = cv::imread(kMire + "image.0250.pgm", cv::IMREAD_GRAYSCALE);
    std::printf("384x288 mire-2 frame 250: %.2f ms a frame\n", time_ms(mire, 100));
  }
}

// Each field out of range is refused with its name, its range and the value in the reason, and
// such options find nothing; the defaults are valid.
TEST(BlobOptions, EachInvalidFieldIsRefusedByName) {
  EXPECT_TRUE(BlobOptions{}.is_valid());
  struct Case {
    const char* field;
    void (*spoil)(BlobOptions&);
  };
  const Case cases[] = {
      {"min_area", [](BlobOptions& o) { o.min_area = 0; }},
      {"max_area", [](BlobOptions& o) { o.max_area = 1; }},
      {"min_axis_ratio", [](BlobOptions& o) { o.min_axis_ratio = 1.5; }},
      {"min_fill", [](BlobOptions& o) { o.min_fill = -0.1; }},
      {"min_contrast", [](BlobOptions& o) { o.min_contrast = std::nan(""); }},
      {"noise_sigma", [](BlobOptions& o) { o.noise_sigma = INFINITY; }},
  };
  cv::Mat frame(64, 64, CV_8UC1, cv::Scalar(20));
  cv::circle(frame, {32, 32}, 5, cv::Scalar(220), cv::FILLED, cv::LINE_AA);
  ASSERT_EQ(detect_blobs(frame).size(), 1u);
  for (const Case& c : cases) {
    BlobOptions o;
    c.spoil(o);
    std::string why;
    EXPECT_FALSE(o.is_valid(&why)) << c.field;
    EXPECT_EQ(why.rfind(std::string(c.field) + " must be ", 0), 0u) << why;
    EXPECT_NE(why.find("(got "), std::string::npos) << why;
    EXPECT_TRUE(detect_blobs(frame, o).empty()) << c.field;
  }
}

}  // namespace
}  // namespace artrack::detect
