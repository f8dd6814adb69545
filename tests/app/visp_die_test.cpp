// ViSP's die (the cube/ recording, Debian visp-images-data, GPL-2, read in place): the pip
// model measured from its images (data/visp_die/scene_pips.json, tests/bench/die_measure.cpp)
// reproduces the pips the blob detector finds. Frames 0-39, posed by the edge track from
// data/visp_die/scene_prior.json's first pose (the frames the measurement used), each frame's
// pose refitted on its pips (track::SpotFaces::follow): the pips of the faces seen are found,
// and fit the model within kPipFitPx.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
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
// The model fits each frame's pips within this RMS (pixels): the centroids' own noise on this
// recording is about 0.1-0.2 px (mire-2's dots, the same camera family: data/README.md), the
// grid's fit to each face leaves a few tenths of a millimetre (docs/FINDINGS.md).
constexpr double kPipFitPx = 0.5;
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
  track::ObjectTracker tracker(edges->targets.at(0).model, edges->targets.at(0).tracking,
                               calib->camera);
  track::TargetState state = tracker.initial_state();
  int fitted = 0;
  double worst = 0;
  for (int f = 0; f < 40; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "/image.%04d.pgm", f);
    const cv::Mat gray = cv::imread(kDir + name, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty()) << f;
    const track::ObjectTrack r = tracker.track(state, {}, &gray);
    if (r.status != track::TargetStatus::ok || r.uncertain) continue;
    const track::SpotReading pip = faces.follow(calib->camera, detect::detect_blobs(gray),
                                                r.cam_from_target, 6, std::cos(60 * M_PI / 180));
    ASSERT_TRUE(pip.ok) << f;
    EXPECT_LE(pip.rms_px, kPipFitPx) << f;
    EXPECT_GE(pip.model_ids.size(), kMinFoundShare * pip.expected) << f;
    worst = std::max(worst, pip.rms_px);
    ++fitted;
  }
  std::printf("[ figures  ] %d frames fitted, worst pip RMS %.3f px\n", fitted, worst);
  EXPECT_GE(fitted, 35);
}

}  // namespace
}  // namespace artrack
