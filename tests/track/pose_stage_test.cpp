// The pose stage alone, on correspondences made from known poses (no detector): the per-target
// state it keeps (acquired, tracked, lost, reacquired; the warm start and the planar choice),
// the row order, and the enums' file spellings.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <utility>
#include <random>

#include "artrack/core/metrics.hpp"
#include "artrack/core/synthetic.hpp"
#include "artrack/track/pose_stage.hpp"

namespace artrack {
namespace {

constexpr double kTagSize = 0.05;
// Noise-free corners: the pose comes back to well within this.
constexpr double kExactDeg = 1e-6;

Camera camera() {
  Camera c;
  c.fx = c.fy = 700;
  c.cx = 320;
  c.cy = 240;
  return c;
}

detect::TargetModel tag_target(const std::string& name) {
  detect::TargetModel m;
  m.name = name;
  m.kind = detect::TargetModel::Kind::tags;
  m.tags.push_back({7, kTagSize, Pose{}});
  return m;
}

detect::Correspondences seen(const detect::TargetModel& m, const Pose& truth) {
  detect::Correspondences c;
  c.target = m.name;
  c.model = &m;
  for (int k = 0; k < 4; ++k) {
    c.object.push_back(detect::tag_corner(kTagSize, k));
    const Vec2 px = camera().project(truth * c.object.back());
    c.image_px.emplace_back(px.x(), px.y());
  }
  return c;
}

Pose pose_at(int f) {
  return synthetic::look_at(Vec3(0.05 + 0.01 * f, -0.03, -0.4), Vec3(0, 0, 0));
}

TEST(PoseStage, KeepsOneStatePerTargetAcrossAcquisitionLossAndReacquisition) {
  const std::vector<detect::TargetModel> models = {tag_target("board"), tag_target("other")};
  const std::vector<track::TrackingOptions> tracking(models.size());
  track::PoseStage stage(models, tracking, camera());
  // Frames 0-2 seen, 3 not, 4-5 seen again; "other" is never seen.
  const bool visible[] = {true, true, true, false, true, true};
  const track::TrackState expected[] = {track::TrackState::acquired, track::TrackState::tracked,
                                        track::TrackState::tracked,  track::TrackState::lost,
                                        track::TrackState::reacquired, track::TrackState::tracked};
  for (int f = 0; f < 6; ++f) {
    track::FrameDetections frame;
    if (visible[f]) frame.found.push_back(seen(models[0], pose_at(f)));
    const auto rows = stage.process(frame);
    ASSERT_EQ(rows.size(), 2u);
    // Seen targets first, then the ones not seen, in the scene's order.
    EXPECT_EQ(rows[0].target, "board");
    EXPECT_EQ(rows[1].target, "other");
    EXPECT_EQ(rows[1].status, track::TargetStatus::not_seen);
    EXPECT_EQ(rows[1].track, track::TrackState::none);
    EXPECT_EQ(rows[0].track, expected[f]) << "frame " << f;
    if (visible[f]) {
      ASSERT_TRUE(rows[0].ok()) << "frame " << f;
      EXPECT_LT(rotation_error_rad(pose_at(f).rotation, rows[0].cam_from_target.rotation) * 180 /
                    M_PI,
                kExactDeg);
      EXPECT_EQ(rows[0].points, 4);
      EXPECT_LT(rows[0].rms_px, 1e-6);
    } else {
      EXPECT_EQ(rows[0].status, track::TargetStatus::not_seen);
      // A lost tag has no warm start left: the next sighting is solved from scratch.
      EXPECT_FALSE(stage.state("board")->last.has_value());
    }
  }
  const track::TargetState* s = stage.state("board");
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->acquisitions, 2);
  EXPECT_EQ(s->losses, 1);
  EXPECT_EQ(stage.state("other")->acquisitions, 0);
}

TEST(PoseStage, AssumedNoiseGivesEachTagRowNplsPredictedError) {
  const std::vector<detect::TargetModel> models = {tag_target("board")};
  const std::vector<track::TrackingOptions> tracking(1);
  track::PoseStage quiet(models, tracking, camera());
  track::PoseStage noisy(models, tracking, camera(), /*assumed_noise_px=*/0.5);
  track::FrameDetections frame;
  frame.found.push_back(seen(models[0], pose_at(0)));
  EXPECT_TRUE(std::isnan(quiet.process(frame)[0].predicted_error));
  const double predicted = noisy.process(frame)[0].predicted_error;
  EXPECT_TRUE(std::isfinite(predicted));
  EXPECT_GT(predicted, 0);
}

// Issue 24 item 6 through the pose stage, as poses.csv and Python get it: a tag held still
// in front of a camera whose pixels are not square and whose lens distorts, 500 frames of
// fresh corner noise (0.4 px per coordinate, seeded): each row's covariance, at the noise the
// target's residuals show pooled over its frames, predicts the spread of the rows' poses,
// each of the 6 standard deviations (RMS of the rows' predicted ones) within 20 %.
TEST(PoseStage, EachRowsCovariancePredictsTheSpreadOfItsPoses) {
  Camera cam = camera();
  cam.fx = 720, cam.fy = 680;
  cam.dist = {-0.22, 0.06, 0.0005, 0.0004, 0};
  const std::vector<detect::TargetModel> models = {tag_target("tag")};
  const std::vector<track::TrackingOptions> tracking(models.size());
  constexpr double kNoisePx = 0.4;
  int setup = 0;
  for (const auto& [distance, view_deg] : {std::pair{0.25, 20.0}, {0.4, 45.0}, {0.6, 60.0}}) {
    track::PoseStage stage(models, tracking, cam);
    const double v = view_deg * M_PI / 180, a = 0.7 * setup;
    const Pose truth = synthetic::look_at(
        distance * Vec3(std::sin(v) * std::cos(a), std::sin(v) * std::sin(a), -std::cos(v)),
        Vec3(0.01, 0.01, 0));
    std::mt19937_64 rng(300 + setup++);
    std::normal_distribution<double> noise(0, kNoisePx);
    Eigen::Matrix<double, 6, 1> empirical = Eigen::Matrix<double, 6, 1>::Zero(),
                                predicted = Eigen::Matrix<double, 6, 1>::Zero();
    int posed = 0;
    for (int f = 0; f < 500; ++f) {
      detect::Correspondences c;
      c.target = "tag";
      c.model = &models[0];
      for (int k = 0; k < 4; ++k) {
        c.object.push_back(detect::tag_corner(kTagSize, k));
        const Vec2 px = cam.project(truth * c.object.back()) + Vec2(noise(rng), noise(rng));
        c.image_px.emplace_back(px.x(), px.y());
      }
      track::FrameDetections frame;
      frame.found.push_back(c);
      const auto rows = stage.process(frame);
      ASSERT_EQ(rows.size(), 1u);
      if (!rows[0].ok() || !rows[0].covariance.allFinite()) continue;
      ++posed;
      Eigen::Matrix<double, 6, 1> e;
      e.head<3>() =
          rodrigues_from_rotation(rows[0].cam_from_target.rotation * truth.rotation.transpose());
      e.tail<3>() = rows[0].cam_from_target.translation - truth.translation;
      empirical += e.cwiseProduct(e);
      predicted += rows[0].covariance.diagonal();
      EXPECT_GE(rows[0].covariance_noise_px, track::kMinCovarianceNoisePx);
    }
    ASSERT_GE(posed, 490);
    empirical = (empirical / posed).cwiseSqrt();
    predicted = (predicted / posed).cwiseSqrt();
    std::printf("pose stage %.2f m %2.0f deg: predicted / empirical std (wx wy wz tx ty tz)",
                distance, view_deg);
    for (int i = 0; i < 6; ++i) {
      std::printf(" %.3f", predicted(i) / empirical(i));
      EXPECT_NEAR(predicted(i) / empirical(i), 1.0, 0.2)
          << distance << " m " << view_deg << " deg, axis " << i;
    }
    std::printf("\n");
  }
}

TEST(TargetState, PredictsAtConstantVelocityAndFromTheLastPoseAfterAMiss) {
  track::TargetState s;
  const Pose a = pose_at(0), b = pose_at(1);
  s.accept(a);
  EXPECT_LT((s.predict().translation - a.translation).norm(), 1e-12);  // no velocity yet
  s.accept(b);
  const Pose expected = b * a.inverse() * b;
  EXPECT_LT((s.predict().translation - expected.translation).norm(), 1e-12);
  s.miss();
  EXPECT_LT((s.predict().translation - b.translation).norm(), 1e-12);
}

TEST(TrackingEnums, AreSpelledAsPosesCsvWritesThem) {
  EXPECT_EQ(track::to_string(track::TargetStatus::not_seen), "not_seen");
  EXPECT_EQ(track::to_string(track::target_status(Status::not_converged)), "not_converged");
  EXPECT_EQ(track::to_string(track::track_method(Method::planar_oi)), "planar+oi");
  EXPECT_EQ(track::to_string(track::TrackMethod::match_oi_edges), "match+oi+edges");
  EXPECT_EQ(track::to_string(track::TrackMethod::edges_oi), "edges+oi");
  EXPECT_EQ(track::to_string(track::TrackState::none), "");
  EXPECT_EQ(track::to_string(track::TrackState::reacquired), "reacquired");
}

}  // namespace
}  // namespace artrack
