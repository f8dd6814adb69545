// Seeded pose sequences with cuts, shake, jerks and occlusion, for the pose filter (issue 23
// item 5): the measurements a tag board's detector would give, made in process (no video), so
// that a test can run many clips in a second.
//
// A clip is four acts of `frames_per_act` frames at 30 fps, each starting with a cut (the
// camera somewhere else), over a 2x2 board of 5 cm tags (16 corners; 7 cm between tag centres)
// seen through f = 1000 (1280x720, no distortion):
//   near     : 0.36-0.50 m, a slow orbit;
//   shaken   : the same distance, a hand's tremor of 0.8-1.6 deg at 3-7 Hz and two jerks of the
//              aim (1.5-3 deg in one frame, kept);
//   far      : 1.0-1.4 m (the board ~100 px across), a slow orbit;
//   occluded : near, the tags hidden one by one (in the order 2, 0, 3, 1) and uncovered again,
//              one tag always in view.
// Corners carry Gaussian noise (0.15 px, clipped at 3 sigma); with `glitches`, in each act one
// frame is a glitch (one tag's corners 4 px off in one direction, a bad detection nothing
// confirms; the random draws are the same either way). Each frame
// is solved by core's solve() (auto: planar + OI, with its reprojection step), the planar
// alternative taken where its residual is close and it is nearer the previous pose, as the
// pose stage does; its covariance is pose_covariance at the noise the pipeline gives the filter
// (sqrt(2) sigma: track/pose_stage.cpp).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "artrack/core/metrics.hpp"
#include "artrack/core/pose_covariance.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/synthetic.hpp"
#include "artrack/track/pose_filter.hpp"

namespace artrack::test {

struct ClipFrame {
  double time_s = 0;
  int act = 0;
  Pose truth;
  bool measured = false;
  Pose measurement;
  Mat6 covariance = Mat6::Zero();
  bool jump = false;    // a cut or a jerk happened at this frame
  bool glitch = false;  // a bad detection
  int tags = 0;         // tags in view
};

struct JumpClip {
  std::vector<ClipFrame> frames;
  static constexpr std::array<const char*, 4> kActs = {"near", "shaken", "far", "occluded"};
};

inline std::vector<Vec3> board_tag_corners(int tag) {
  const double half = 0.025, pitch = 0.07;
  const Vec3 centre((tag % 2 - 0.5) * pitch, (0.5 - tag / 2) * pitch, 0);
  return {centre + Vec3(-half, -half, 0), centre + Vec3(half, -half, 0),
          centre + Vec3(half, half, 0), centre + Vec3(-half, half, 0)};
}

inline JumpClip make_jump_clip(uint64_t seed, bool glitches = true, int frames_per_act = 90) {
  constexpr double kFps = 30, kF = 1000, kCx = 639.5, kCy = 359.5, kSigmaPx = 0.15;
  constexpr double kDeg = std::numbers::pi / 180;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const auto uniform = [&](double a, double b) { return a + (b - a) * u(rng); };
  std::normal_distribution<double> gauss(0, 1);
  const auto noise = [&] {
    double g;
    do g = gauss(rng);
    while (std::abs(g) > 3);
    return g * kSigmaPx;
  };
  JumpClip clip;
  std::optional<Pose> last;
  for (int act = 0; act < 4; ++act) {
    const bool far = act == 2;
    const double d0 = far ? uniform(1.0, 1.2) : uniform(0.36, 0.42);
    const double d1 = far ? uniform(1.2, 1.4) : uniform(0.42, 0.5);
    const double az0 = uniform(0, 2 * std::numbers::pi), el0 = uniform(50, 70) * kDeg;
    const double orbit = uniform(-0.25, 0.25);  // rad/s
    const Vec3 aim_target(uniform(-0.02, 0.02), uniform(-0.02, 0.02), 0);
    // Shake: two sinusoids per axis; jerks at two frames, kept.
    const double amp = act == 1 ? uniform(0.8, 1.6) * kDeg : 0;
    const double f1 = uniform(3, 7), f2 = uniform(3, 7), p1 = uniform(0, 6.3), p2 = uniform(0, 6.3);
    std::vector<int> jerks;
    if (act == 1) {
      jerks.push_back(static_cast<int>(uniform(15, 40)));
      jerks.push_back(static_cast<int>(uniform(50, frames_per_act - 15)));
    }
    Vec3 jerk_aim = Vec3::Zero();
    int glitch = static_cast<int>(uniform(8, frames_per_act - 8));
    for (int j : jerks)
      if (std::abs(glitch - j) < 5) glitch = (j + frames_per_act / 2) % (frames_per_act - 10) + 5;
    for (int f = 0; f < frames_per_act; ++f) {
      ClipFrame frame;
      const double t = f / kFps;
      frame.time_s = (act * frames_per_act + f) / kFps;
      frame.act = act;
      frame.jump = f == 0 && act > 0;
      const double d = d0 + (d1 - d0) * f / frames_per_act;
      const double az = az0 + orbit * t, el = el0 + 0.1 * std::sin(0.7 * t);
      const Vec3 eye = d * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      Pose truth = synthetic::look_at(eye, aim_target);
      if (std::find(jerks.begin(), jerks.end(), f) != jerks.end()) {
        const double angle = uniform(1.5, 3) * kDeg, dir = uniform(0, 2 * std::numbers::pi);
        jerk_aim += angle * Vec3(std::cos(dir), std::sin(dir), 0);
        frame.jump = true;
      }
      const Vec3 tremor = amp * Vec3(std::sin(2 * std::numbers::pi * f1 * t + p1),
                                     std::sin(2 * std::numbers::pi * f2 * t + p2), 0);
      const Mat3 aim = rotation_from_rodrigues(jerk_aim + tremor);
      truth = Pose(aim * truth.rotation, aim * truth.translation);  // turned about its centre
      frame.truth = truth;
      // Tags in view: the occluded act hides 2, 0, 3 in turn and uncovers them in reverse.
      std::vector<int> tags = {0, 1, 2, 3};
      if (act == 3) {
        const int order[3] = {2, 0, 3};
        const int stage = f * 7 / frames_per_act;  // 0..6
        const int hidden = stage <= 3 ? stage : 6 - stage;
        for (int k = 0; k < hidden; ++k) tags.erase(std::find(tags.begin(), tags.end(), order[k]));
      }
      frame.tags = static_cast<int>(tags.size());
      frame.glitch = glitches && f == glitch;
      const int glitch_tag = tags[static_cast<size_t>(uniform(0, 0.999) * static_cast<double>(tags.size()))];
      const double gdir = uniform(0, 2 * std::numbers::pi);
      std::vector<Vec3> object;
      std::vector<Vec2> image;
      for (int tag : tags)
        for (const Vec3& corner : board_tag_corners(tag)) {
          const Vec3 c = truth * corner;
          Vec2 px(kF * c.x() / c.z() + kCx + noise(), kF * c.y() / c.z() + kCy + noise());
          if (frame.glitch && tag == glitch_tag) px += 4.0 * Vec2(std::cos(gdir), std::sin(gdir));
          object.push_back(corner);
          image.push_back(Vec2((px.x() - kCx) / kF, (px.y() - kCy) / kF));
        }
      const PoseResult solved = solve(Method::automatic, object, image);
      if (solved.ok()) {
        PoseResult chosen = solved;
        const PoseResult* alt = solved.alternative();
        if (alt && last && alt->ok() && alt->residual_rms < 1.5 * chosen.residual_rms &&
            rotation_error_rad(last->rotation, alt->cam_from_object.rotation) <
                rotation_error_rad(last->rotation, chosen.cam_from_object.rotation))
          chosen = *alt;
        const double sigma_px = std::max(std::sqrt(2.0) * kSigmaPx, 0.05);
        if (const auto c = pose_covariance(chosen.cam_from_object, object, sigma_px / kF)) {
          frame.measured = true;
          frame.measurement = chosen.cam_from_object;
          frame.covariance = *c;
          last = chosen.cam_from_object;
        }
      }
      clip.frames.push_back(frame);
    }
  }
  return clip;
}

// What the filter draws for each frame, as the pipeline runs it: the causal output (lag 0),
// or with look-ahead the smoothed pose `lag` frames later (track/pose_stage.cpp,
// smooth_late), and the state the frames after it left it in.
struct Drawn {
  std::vector<Pose> pose;
  std::vector<track::SmoothState> state;
};
inline Drawn run_filter(const JumpClip& clip, int lag) {
  track::PoseFilterOptions options;
  options.lag = lag;
  track::PoseFilter filter(options);
  Drawn out;
  out.pose.resize(clip.frames.size());
  out.state.assign(clip.frames.size(), track::SmoothState::none);
  const auto late = [&](size_t k) {
    if (!clip.frames[k].measured) return;
    if (const auto p = filter.smoothed(clip.frames[k].time_s)) out.pose[k] = *p;
    if (const auto s = filter.state_at(clip.frames[k].time_s)) out.state[k] = *s;
  };
  for (size_t f = 0; f < clip.frames.size(); ++f) {
    const ClipFrame& frame = clip.frames[f];
    if (frame.measured) {
      const auto o = filter.update(frame.time_s, frame.measurement, frame.covariance);
      out.pose[f] = o.pose;
      out.state[f] = o.state;
    }
    if (lag > 0 && f >= static_cast<size_t>(lag)) late(f - static_cast<size_t>(lag));
  }
  if (lag > 0)
    for (size_t k = clip.frames.size() - std::min(clip.frames.size(), static_cast<size_t>(lag));
         k < clip.frames.size(); ++k)
      late(k);
  return out;
}

// The four goals' figures on one clip.
struct ActFigures {
  double raw_mean = 0, raw_p95 = 0, drawn_mean = 0, drawn_p95 = 0;
  int frames = 0;
};
struct ClipFigures {
  std::array<ActFigures, 4> acts;
  double worst_excess_deg = 0;  // drawn error minus measurement error, worst frame
  int jumps = 0;
  // Frames of one jump (it and the 4 after it) drawn more than 0.5 deg off and further off
  // than their measurement.
  int worst_jump_frames_off = 0;
  int jump_outliers = 0;          // jump frames left as outliers
  int other_outliers = 0, glitch_outliers = 0, glitches = 0;
};

inline double p95(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(0.95 * static_cast<double>(v.size() - 1) + 0.5)];
}

inline ClipFigures clip_figures(const JumpClip& clip, const Drawn& drawn) {
  constexpr double kDegPerRad = 180 / std::numbers::pi;
  ClipFigures fig;
  std::array<std::vector<double>, 4> raw, shown;
  for (size_t f = 0; f < clip.frames.size(); ++f) {
    const ClipFrame& frame = clip.frames[f];
    if (!frame.measured) continue;
    const double r = rotation_error_rad(frame.truth.rotation, frame.measurement.rotation) * kDegPerRad;
    const double s = rotation_error_rad(frame.truth.rotation, drawn.pose[f].rotation) * kDegPerRad;
    raw[frame.act].push_back(r);
    shown[frame.act].push_back(s);
    fig.worst_excess_deg = std::max(fig.worst_excess_deg, s - r);
    const bool outlier = drawn.state[f] == track::SmoothState::outlier;
    if (frame.glitch) {
      ++fig.glitches;
      fig.glitch_outliers += outlier;
    } else if (frame.jump) {
      fig.jump_outliers += outlier;
    } else {
      fig.other_outliers += outlier;
    }
    if (frame.jump) {
      ++fig.jumps;
      int off = 0;
      for (size_t k = f; k < std::min(clip.frames.size(), f + 5); ++k) {
        if (k > f && clip.frames[k].jump) break;
        if (!clip.frames[k].measured) continue;
        // Off: more than 0.5 deg from the truth, and further than the measurement (a far
        // tag's measurement may itself be that far off; drawing it is no failure to follow).
        const double e = rotation_error_rad(clip.frames[k].truth.rotation, drawn.pose[k].rotation);
        const double m = rotation_error_rad(clip.frames[k].truth.rotation, clip.frames[k].measurement.rotation);
        if (e * kDegPerRad > 0.5 && e > m) ++off;
      }
      fig.worst_jump_frames_off = std::max(fig.worst_jump_frames_off, off);
    }
  }
  for (int a = 0; a < 4; ++a) {
    ActFigures& act = fig.acts[a];
    act.frames = static_cast<int>(raw[a].size());
    for (double x : raw[a]) act.raw_mean += x / act.frames;
    for (double x : shown[a]) act.drawn_mean += x / act.frames;
    act.raw_p95 = p95(raw[a]);
    act.drawn_p95 = p95(shown[a]);
  }
  return fig;
}

}  // namespace artrack::test
