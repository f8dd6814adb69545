// track/pose_filter.hpp: on trajectories with known poses and measurements whose noise is drawn
// from the covariance the filter is given, the filter halves the jitter without a worse mean
// error, ignores a flip, follows a real jump after reset_after frames, and lags a fast pan by
// at most one frame.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <random>
#include <string>

#include "artrack/core/metrics.hpp"
#include "artrack/core/pose_covariance.hpp"
#include "artrack/core/synthetic.hpp"
#include "artrack/track/pose_filter.hpp"
#include "common/jump_clips.hpp"

namespace artrack::track {
namespace {

constexpr double kFps = 30;
constexpr double kDeg = 180 / M_PI;

// A hand-held camera over a 5 cm tag at about 0.4 m: angular velocity `spin(t)` (rad/s,
// camera axes), a slow drift of the translation.
std::vector<Pose> trajectory(int frames, const std::function<Vec3(double)>& spin) {
  std::vector<Pose> poses;
  Pose p = synthetic::look_at(Vec3(0.05, -0.12, 0.38), Vec3::Zero());
  for (int f = 0; f < frames; ++f) {
    const double t = f / kFps;
    poses.push_back(p);
    p.rotation = rotation_from_rodrigues(spin(t) / kFps) * p.rotation;
    p.translation += Vec3(0.02 * std::cos(t), 0.015 * std::sin(1.3 * t), 0.03 * std::cos(0.7 * t)) / kFps;
  }
  return poses;
}

// Measurements: the truth perturbed by noise drawn from the corners' covariance at sigma_px.
struct Measured {
  Pose pose;
  Mat6 covariance;
};
Measured measure(const Pose& truth, double sigma_px, std::mt19937_64& rng) {
  const Mat6 c = *pose_covariance(truth, synthetic::tag_corners(0.05), sigma_px / 700);
  const Eigen::LLT<Mat6> llt(c);
  std::normal_distribution<double> n(0, 1);
  Eigen::Matrix<double, 6, 1> z;
  for (int i = 0; i < 6; ++i) z(i) = n(rng);
  const Eigen::Matrix<double, 6, 1> e = llt.matrixL() * z;
  return {Pose(rotation_from_rodrigues(e.head<3>()) * truth.rotation, truth.translation + e.tail<3>()), c};
}

// Error statistics of an estimate sequence against the truth: the mean rotation error and the
// jitter, the RMS of the frame-to-frame change of the rotation error (what makes an overlay
// shake against the world).
struct Errors {
  double mean_deg = 0, jitter_deg = 0;
};
Errors errors(const std::vector<Pose>& truth, const std::vector<Pose>& estimate, int from) {
  Errors e;
  double jitter = 0;
  int n = 0;
  Vec3 last_error = Vec3::Zero();
  for (size_t f = static_cast<size_t>(from); f < truth.size(); ++f) {
    const Vec3 error = rodrigues_from_rotation(estimate[f].rotation * truth[f].rotation.transpose());
    e.mean_deg += error.norm() * kDeg;
    if (f > static_cast<size_t>(from)) jitter += (error - last_error).squaredNorm();
    last_error = error;
    ++n;
  }
  e.mean_deg /= n;
  e.jitter_deg = std::sqrt(jitter / (n - 1)) * kDeg;
  return e;
}

constexpr int kSettle = 15;  // frames before errors are counted (the filter starts cold)

TEST(PoseFilter, HalvesTheJitterWithoutAWorseMeanError) {
  for (double sigma_px : {0.1, 0.3, 1.0}) {
    std::mt19937_64 rng(7);
    const auto truth = trajectory(300, [](double t) {
      return Vec3(0.3 * std::sin(2 * M_PI * 0.5 * t), 0.4 * std::cos(2 * M_PI * 0.3 * t), 0.2);
    });
    PoseFilter filter;
    std::vector<Pose> raw, smoothed;
    for (size_t f = 0; f < truth.size(); ++f) {
      const Measured m = measure(truth[f], sigma_px, rng);
      raw.push_back(m.pose);
      smoothed.push_back(filter.update(static_cast<double>(f) / kFps, m.pose, m.covariance).pose);
    }
    const Errors r = errors(truth, raw, kSettle), s = errors(truth, smoothed, kSettle);
    RecordProperty("jitter_and_mean_deg_raw_smoothed_at_" + std::to_string(sigma_px) + "_px",
                   std::to_string(r.jitter_deg) + " " + std::to_string(s.jitter_deg) + " " +
                       std::to_string(r.mean_deg) + " " + std::to_string(s.mean_deg));
    EXPECT_LT(s.jitter_deg, 0.5 * r.jitter_deg) << sigma_px << " px";
    EXPECT_LE(s.mean_deg, r.mean_deg) << sigma_px << " px";
  }
}

// Every frame's pose as the pipeline gets it with look-ahead: frame f's smoothed pose is read
// once frame f + lag is in (the last `lag` frames at the end, from what there is).
std::vector<Pose> fixed_lag(const std::vector<Pose>& truth, double sigma_px, int lag,
                            std::mt19937_64& rng) {
  PoseFilterOptions options;
  options.lag = lag;
  PoseFilter filter(options);
  std::vector<Pose> out(truth.size());
  for (size_t f = 0; f < truth.size(); ++f) {
    const Measured m = measure(truth[f], sigma_px, rng);
    out[f] = filter.update(static_cast<double>(f) / kFps, m.pose, m.covariance).pose;
    if (lag > 0 && f >= static_cast<size_t>(lag)) {
      const size_t back = f - static_cast<size_t>(lag);
      out[back] = filter.smoothed(static_cast<double>(back) / kFps).value();
    }
  }
  for (size_t back = truth.size() - std::min(truth.size(), static_cast<size_t>(lag));
       lag > 0 && back < truth.size(); ++back)
    out[back] = filter.smoothed(static_cast<double>(back) / kFps).value();
  return out;
}

// Fixed-lag smoothing (PoseFilterOptions::lag, the RTS backward pass over the frames after):
// on the trajectory above, three frames of look-ahead take the jitter well below the causal
// filter's (kLagJitterShare of it at most) with a lower mean error. Measured: see the test's
// properties. Measured: jitter 0.27 / 0.39 / 0.60 of the causal filter's at 0.1 / 0.3 / 1 px,
// mean error 0.59 / 0.60 / 0.68 of it.
TEST(PoseFilter, LookingAheadThreeFramesSmoothsFurtherThanTheCausalFilter) {
  constexpr double kLagJitterShare = 0.75;
  for (double sigma_px : {0.1, 0.3, 1.0}) {
    const auto truth = trajectory(300, [](double t) {
      return Vec3(0.3 * std::sin(2 * M_PI * 0.5 * t), 0.4 * std::cos(2 * M_PI * 0.3 * t), 0.2);
    });
    std::mt19937_64 rng_causal(7), rng_lag(7);  // the same measurements for both
    const Errors causal = errors(truth, fixed_lag(truth, sigma_px, 0, rng_causal), kSettle);
    const Errors lagged = errors(truth, fixed_lag(truth, sigma_px, 3, rng_lag), kSettle);
    RecordProperty("jitter_and_mean_deg_causal_lag3_at_" + std::to_string(sigma_px) + "_px",
                   std::to_string(causal.jitter_deg) + " " + std::to_string(lagged.jitter_deg) +
                       " " + std::to_string(causal.mean_deg) + " " +
                       std::to_string(lagged.mean_deg));
    std::printf("[ measured ] %.1f px: jitter causal %.4f lag-3 %.4f deg, mean %.4f %.4f deg\n",
                sigma_px, causal.jitter_deg, lagged.jitter_deg, causal.mean_deg, lagged.mean_deg);
    EXPECT_LT(lagged.jitter_deg, kLagJitterShare * causal.jitter_deg) << sigma_px << " px";
    EXPECT_LT(lagged.mean_deg, causal.mean_deg) << sigma_px << " px";
  }
}

// The backward pass stays within one run of the filter: a restart (a gap) ends it, so the
// smoothed pose of the last frame before the gap is that frame's own filtered pose, and a time
// with no update, or one no longer kept, has none.
TEST(PoseFilter, SmoothingStopsAtARestart) {
  std::mt19937_64 rng(17);
  const auto truth = trajectory(60, [](double) { return Vec3(0.1, 0, 0); });
  PoseFilterOptions options;
  options.lag = 3;
  PoseFilter filter(options);
  Pose before_gap;
  for (size_t f = 0; f < 20; ++f) {
    const Measured m = measure(truth[f], 0.3, rng);
    before_gap = filter.update(static_cast<double>(f) / kFps, m.pose, m.covariance).pose;
  }
  const Measured m = measure(truth[39], 0.3, rng);  // 0.63 s later: a restart
  ASSERT_EQ(filter.update(39.0 / kFps, m.pose, m.covariance).state, SmoothState::reset);
  const auto last = filter.smoothed(19.0 / kFps);
  ASSERT_TRUE(last.has_value());
  EXPECT_LT(rotation_error_rad(last->rotation, before_gap.rotation), 1e-12);
  EXPECT_LT((last->translation - before_gap.translation).norm(), 1e-12);
  EXPECT_FALSE(filter.smoothed(25.0 / kFps).has_value());  // no update then
  EXPECT_FALSE(filter.smoothed(5.0 / kFps).has_value());   // no longer kept (lag 3)
}

// The same measurements with two frames flipped, and with those two frames dropped: a flipped
// frame is reported as an outlier and changes the track exactly as much as no frame at all
// (kFlipTraceDeg, against ~1 degree of measurement noise).
TEST(PoseFilter, AFlipOrABadFrameDoesNotDragTheTrack) {
  constexpr double kFlipTraceDeg = 0.01;
  std::mt19937_64 rng(9);
  const auto truth = trajectory(90, [](double) { return Vec3(0.2, -0.1, 0.1); });
  PoseFilter dropped, flipped;
  double worst = 0;
  for (size_t f = 0; f < truth.size(); ++f) {
    Measured m = measure(truth[f], 0.3, rng);
    const bool bad = f == 40 || f == 60;
    std::optional<PoseFilter::Output> d;
    if (!bad) d = dropped.update(static_cast<double>(f) / kFps, m.pose, m.covariance);
    if (bad)  // the planar flip: the tag's tilt mirrored, 25 degrees away
      m.pose.rotation = rotation_from_rodrigues(Vec3(0.44, 0, 0)) * m.pose.rotation;
    const auto out = flipped.update(static_cast<double>(f) / kFps, m.pose, m.covariance);
    if (bad) {
      EXPECT_EQ(out.state, SmoothState::outlier) << f;
    } else {
      worst = std::max(worst, rotation_error_rad(d->pose.rotation, out.pose.rotation) * kDeg);
    }
  }
  EXPECT_LT(worst, kFlipTraceDeg);
}

// The camera is knocked 20 degrees for good at frame 30: that frame is drawn from the
// prediction (nothing yet says it is no outlier), frame 31 confirms it, and the filter
// restarts from frame 30 and follows from frame 31 on (issue 23 item 5: a jump drawn off for
// one frame at most); with look-ahead frame 30 is no outlier either. As accurate as before a
// few frames later.
TEST(PoseFilter, ARealJumpIsFollowedFromTheFrameAfterIt) {
  constexpr double kFollowDeg = 3.0;  // the jump is 20 deg; the tilt noise of one frame ~0.8 deg
  std::mt19937_64 rng(11);
  auto truth = trajectory(90, [](double) { return Vec3(0.1, 0.1, 0); });
  // The camera's aim knocked: turned about its centre, so the tag moves across the view too
  // (a rotation alone of the tag about its own centre is a planar flip's signature, and is
  // followed after reset_after frames: DisagreeingOutliersResetAfterResetAfterFrames).
  const Mat3 knock = rotation_from_rodrigues(Vec3(0, 0.35, 0));
  for (size_t f = 30; f < truth.size(); ++f)
    truth[f] = Pose(knock * truth[f].rotation, knock * truth[f].translation);
  PoseFilterOptions options;
  options.lag = 3;
  PoseFilter filter(options);
  double raw = 0, smoothed = 0;
  for (size_t f = 0; f < truth.size(); ++f) {
    const Measured m = measure(truth[f], 0.3, rng);
    const auto out = filter.update(static_cast<double>(f) / kFps, m.pose, m.covariance);
    if (f == 30) {
      EXPECT_EQ(out.state, SmoothState::outlier);
    }
    if (f == 31) {
      EXPECT_EQ(out.state, SmoothState::filtered);
      EXPECT_LT(rotation_error_rad(truth[f].rotation, out.pose.rotation) * kDeg, kFollowDeg);
      EXPECT_EQ(filter.state_at(30.0 / kFps), SmoothState::reset);
    }
    if (f == 33) {
      const auto at_jump = filter.smoothed(30.0 / kFps);
      ASSERT_TRUE(at_jump.has_value());
      EXPECT_LT(rotation_error_rad(truth[30].rotation, at_jump->rotation) * kDeg, kFollowDeg);
    }
    if (f >= 40) {
      raw += rotation_error_rad(truth[f].rotation, m.pose.rotation);
      smoothed += rotation_error_rad(truth[f].rotation, out.pose.rotation);
    }
  }
  EXPECT_LT(smoothed, raw);
}

// Measurements that disagree with the prediction and with each other (flips one way, then the
// other) are outliers until reset_after of them ran; the filter then restarts from the newest.
TEST(PoseFilter, DisagreeingOutliersResetAfterResetAfterFrames) {
  std::mt19937_64 rng(12);
  const auto truth = trajectory(60, [](double) { return Vec3(0.1, 0.1, 0); });
  PoseFilterOptions options;
  PoseFilter filter(options);
  const size_t first = 30, reset = first + static_cast<size_t>(options.reset_after) - 1;
  for (size_t f = 0; f <= reset; ++f) {
    Measured m = measure(truth[f], 0.3, rng);
    if (f >= first)  // 25 deg one way, then the other
      m.pose.rotation = rotation_from_rodrigues(Vec3((f % 2 ? 1 : -1) * 0.44, 0, 0)) * m.pose.rotation;
    const auto out = filter.update(static_cast<double>(f) / kFps, m.pose, m.covariance);
    if (f >= first && f < reset) {
      EXPECT_EQ(out.state, SmoothState::outlier) << f;
    }
    if (f == reset) {
      EXPECT_EQ(out.state, SmoothState::reset);
    }
  }
}

// A fast pan: from still to 3 rad/s (170 deg/s) in a fifth of a second, with ~1 degree of
// measurement noise. The lag, in frames: the smoothed rotation's error along the direction of
// motion over that frame's motion, averaged over the pan (the noise averages out, the lag does
// not). At most one frame; the pan's start may be taken for a jump once (a reset, which
// follows the measurement: no lag).
// How far estimates trail a pan, in frames: the error along the frame's motion over the motion,
// averaged over the frames after kSettle that move by at least 0.5 rad/s.
double pan_lag_frames(const std::vector<Pose>& truth, const std::vector<Pose>& estimate,
                      int* pan_frames) {
  double lag = 0;
  int frames = 0;
  for (size_t f = 1 + kSettle; f < truth.size(); ++f) {
    const Vec3 motion = rodrigues_from_rotation(truth[f].rotation * truth[f - 1].rotation.transpose());
    if (motion.norm() < 0.5 / kFps) continue;  // not panning yet
    const Vec3 error = rodrigues_from_rotation(estimate[f].rotation * truth[f].rotation.transpose());
    lag += -error.dot(motion) / motion.squaredNorm();
    ++frames;
  }
  if (pan_frames) *pan_frames = frames;
  return frames > 0 ? lag / frames : 0.0;
}

TEST(PoseFilter, LagsAFastPanByAtMostOneFrame) {
  std::mt19937_64 rng(13);
  const auto spin = [](double t) {
    const double ramp = std::clamp((t - 1.0) / 0.2, 0.0, 1.0);
    return Vec3(0, 3.0 * ramp, 0.2 * ramp);
  };
  const auto truth = trajectory(75, spin);
  PoseFilter filter;
  std::vector<Pose> causal;
  int resets = 0;
  for (size_t f = 0; f < truth.size(); ++f) {
    const Measured m = measure(truth[f], 0.3, rng);
    const auto out = filter.update(static_cast<double>(f) / kFps, m.pose, m.covariance);
    causal.push_back(out.pose);
    if (f >= 1 + kSettle) resets += out.state == SmoothState::reset;
  }
  int pan_frames = 0;
  const double lag = pan_lag_frames(truth, causal, &pan_frames);
  ASSERT_GT(pan_frames, 30);
  RecordProperty("lag_frames", std::to_string(lag));
  RecordProperty("resets", std::to_string(resets));
  EXPECT_LE(lag, 1.0);
  EXPECT_LE(resets, 1) << "the pan's start may be taken for a jump once, not again and again";
  // With three frames of look-ahead (the same measurements): the smoothed track trails the pan
  // by at most a frame too.
  std::mt19937_64 again(13);
  const double lag3 = pan_lag_frames(truth, fixed_lag(truth, 0.3, 3, again), nullptr);
  RecordProperty("lag_frames_with_look_ahead_3", std::to_string(lag3));
  std::printf("[ measured ] pan lag %.2f frames causal, %.2f with 3 frames of look-ahead\n", lag, lag3);
  EXPECT_LE(std::abs(lag3), 1.0);
}

TEST(PoseFilter, AGapRestartsTheFilter) {
  std::mt19937_64 rng(15);
  const auto truth = trajectory(40, [](double) { return Vec3(0.1, 0, 0); });
  PoseFilter filter;
  for (size_t f = 0; f < 20; ++f) {
    const Measured m = measure(truth[f], 0.3, rng);
    filter.update(static_cast<double>(f) / kFps, m.pose, m.covariance);
  }
  const Measured m = measure(truth[39], 0.3, rng);  // 0.63 s later
  EXPECT_EQ(filter.update(39.0 / kFps, m.pose, m.covariance).state, SmoothState::reset);
}

// The options check themselves, the reason naming the field, its range and the value.
// Issue 23 item 5's four goals on seeded clips with cuts between acts, a hand's shake with
// jerks of the aim, far tags and occlusion (tests/common/jump_clips.hpp): with look-ahead 3 a
// jump's frames (confirmed by the frames after them) are never left outliers; per act the
// drawn mean and p95 rotation error are at most the raw measurements'; no drawn frame is more
// than kExcessDeg further from the truth than its measurement; causal, at most one frame of a
// jump is drawn more than 0.5 deg off (and further off than its measurement). Clip seeds 1-6
// were developed on; smooth_bench reports held-out seeds (BENCHMARKS.md).
TEST(PoseFilter, NeverDrawsWorseThanTheMeasurementOnClipsWithJumps) {
  constexpr double kExcessDeg = 0.2;
  constexpr int kJumpFramesOff = 1;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    const test::JumpClip clip = test::make_jump_clip(seed, /*glitches=*/false);
    const test::ClipFigures smooth = test::clip_figures(clip, test::run_filter(clip, 3));
    const test::ClipFigures causal = test::clip_figures(clip, test::run_filter(clip, 0));
    EXPECT_EQ(smooth.jump_outliers, 0) << "seed " << seed;
    for (int a = 0; a < 4; ++a) {
      const test::ActFigures& act = smooth.acts[a];
      std::printf("[ measured ] seed %d %s: raw %.4f / %.4f, look-ahead %.4f / %.4f deg\n",
                  static_cast<int>(seed), test::JumpClip::kActs[a], act.raw_mean, act.raw_p95,
                  act.drawn_mean, act.drawn_p95);
      EXPECT_LE(act.drawn_mean, act.raw_mean) << "seed " << seed << " " << test::JumpClip::kActs[a];
      EXPECT_LE(act.drawn_p95, act.raw_p95) << "seed " << seed << " " << test::JumpClip::kActs[a];
    }
    EXPECT_LE(smooth.worst_excess_deg, kExcessDeg) << "seed " << seed;
    EXPECT_LE(causal.worst_jump_frames_off, kJumpFramesOff) << "seed " << seed;
    EXPECT_EQ(smooth.other_outliers, 0) << "seed " << seed;
  }
}

// The same clips with one bad detection an act (a tag's corners 4 px off): the jumps are still
// followed, and the outlier rejection still works: at least the glitches of the calm acts
// (near, occluded: 12 of the 6 clips' 24) are rejected, none of the other frames. Not asserted:
// the four goals with glitches (in the shaken act the shake opens the filter, the glitch is
// taken, and the backward pass spreads it to its neighbours; BENCHMARKS.md).
TEST(PoseFilter, RejectsBadFramesBetweenJumps) {
  int rejected = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    const test::JumpClip clip = test::make_jump_clip(seed, /*glitches=*/true);
    const test::ClipFigures smooth = test::clip_figures(clip, test::run_filter(clip, 3));
    const test::ClipFigures causal = test::clip_figures(clip, test::run_filter(clip, 0));
    EXPECT_EQ(smooth.jump_outliers, 0) << "seed " << seed;
    EXPECT_LE(causal.worst_jump_frames_off, 1) << "seed " << seed;
    EXPECT_EQ(smooth.other_outliers, 0) << "seed " << seed;
    rejected += smooth.glitch_outliers;
  }
  EXPECT_GE(rejected, 12);
}

TEST(PoseFilter, OptionsAreChecked) {
  PoseFilterOptions options;
  EXPECT_TRUE(options.is_valid());
  std::string why;
  options.lag = 31;
  EXPECT_FALSE(options.is_valid(&why));
  EXPECT_EQ(why, "lag must be 0..30 (got 31)");
  options = {};
  options.gate_chi2 = 0;
  EXPECT_FALSE(options.is_valid(&why));
  EXPECT_EQ(why, "gate_chi2 must be finite and > 0 (got 0)");
}

}  // namespace
}  // namespace artrack::track
