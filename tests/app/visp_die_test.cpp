// ViSP's die (the cube/ recording, Debian visp-images-data, GPL-2, read in place): the pip
// model measured from its images (data/visp_die/scene_pips.json, tests/bench/die_measure.cpp)
// reproduces the pips the blob detector finds. Frames 0-39 (those whose edge poses the
// measurement used), the pips followed from frame 0's edge pose (track::SpotFaces::follow:
// nearest blobs, OI): the pips of the faces seen are found, and fit the model within kPipFitPx.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <opencv2/imgcodecs.hpp>

#include "artrack/detect/blobs.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/track/object_tracker.hpp"
#include "artrack/track/spot_faces.hpp"
#include "pipeline/scene.hpp"

namespace fs = std::filesystem;

namespace artrack {
namespace {

const std::string kDir = "/usr/share/visp-images-data/ViSP-images/cube";
// The model fits each frame's pips within this RMS (pixels). Measured on frames 0-39: worst
// 0.63 px (the centred square grid against the 2.4 % difference of the two edges' pitches the
// measurement found, and centroids of tilted pips). This bound was set after that measurement,
// on this one recording: it keeps the model from changing unnoticed and is no independent
// check. It checks the pattern's shape (12 pips around a square 4 x 4 grid), not its scale: with
// one face in view a uniformly scaled layout fits as well at another depth, and the scale comes
// from the edge poses (the cube's 84 mm; data/README.md).
constexpr double kPipFitPx = 0.75;
// ... and at least this share of the pips the pose shows are found (a pip at a face's grazing
// angle or merged with the paper's bright edge is not).
constexpr double kMinFoundShare = 0.85;

TEST(VispDie, TheMeasuredPipModelReproducesTheDetectedPips) {
  if (!fs::exists(kDir + "/image.0000.pgm")) GTEST_SKIP() << "Debian visp-images-data is not installed";
  std::string error;
  const auto pips = app::load_scene(ARTRACK_DATA_DIR "/visp_die/scene_pips.json", &error);
  ASSERT_TRUE(pips) << error;
  const auto edges = app::load_scene(ARTRACK_DATA_DIR "/visp_die/scene_prior.json", &error);
  ASSERT_TRUE(edges) << error;
  const auto calib = detect::load_calibration(ARTRACK_DATA_DIR "/visp_die/calib.yml", &error);
  ASSERT_TRUE(calib) << error;
  const detect::TargetModel& die = pips->targets.at(0).model;
  ASSERT_EQ(die.points.size(), 72u);
  EXPECT_EQ(pips->targets.at(0).tracking.symmetries.size(), 24u);
  const track::SpotFaces faces(die, track::SpotFaces::outward_normals(die),
                               pips->targets.at(0).tracking.symmetries);
  // Frame 0's edge pose (scene_prior.json's first pose refined on the outline) starts it; each
  // frame after starts from the last frame's pip pose.
  track::ObjectTracker tracker(edges->targets.at(0).model, edges->targets.at(0).tracking,
                               calib->camera);
  track::TargetState state = tracker.initial_state();
  std::optional<Pose> last;
  int fitted = 0;
  double worst = 0;
  for (int f = 0; f < 40; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "/image.%04d.pgm", f);
    const cv::Mat gray = cv::imread(kDir + name, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty()) << f;
    if (!last) {
      const track::ObjectTrack r = tracker.track(state, {}, &gray);
      ASSERT_EQ(r.status, track::TargetStatus::ok) << "the edge track has no pose of frame 0";
      last = r.cam_from_target;
    }
    const track::SpotReading pip = faces.follow(calib->camera, detect::detect_blobs(gray), *last, 8,
                                                std::cos(60 * M_PI / 180));
    ASSERT_TRUE(pip.ok) << f;
    EXPECT_LE(pip.rms_px, kPipFitPx) << f;
    EXPECT_GE(pip.model_ids.size(), kMinFoundShare * pip.expected) << f;
    worst = std::max(worst, pip.rms_px);
    last = pip.cam_from_target;
    ++fitted;
  }
  std::printf("[ figures  ] %d frames fitted, worst pip RMS %.3f px\n", fitted, worst);
  EXPECT_EQ(fitted, 40);
}

}  // namespace
}  // namespace artrack
