// The pose stage alone, on correspondences made from known poses (no detector): the per-target
// state it keeps (acquired, tracked, lost, reacquired; the warm start and the planar choice),
// the row order, and the enums' file spellings.
#include <gtest/gtest.h>

#include <cmath>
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
