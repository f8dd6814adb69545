// The pose filter (`--smooth`) on seeded clips with cuts, shake, jerks and occlusion
// (tests/common/jump_clips.hpp), against the raw measurements: per clip and act the rotation
// error's mean and p95 raw and drawn (look-ahead 3, and causal), the worst frame's excess of
// the drawn error over its measurement's, the frames of a jump drawn more than 0.5 deg off,
// and the outliers left (jump frames, glitches, others). Issue 23 item 5's goals.
// Usage: smooth_bench [--seed S] [--count N] [--no-glitches] [--dump]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "common/jump_clips.hpp"

int main(int argc, char** argv) {
  uint64_t seed = 1;
  int count = 10;
  bool glitches = true;
  bool dump = false;  // every frame of every clip: truth, measurement and drawn errors, states
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = std::stoull(argv[++i]);
    else if (!std::strcmp(argv[i], "--count") && i + 1 < argc) count = std::stoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--dump")) dump = true;
    else if (!std::strcmp(argv[i], "--no-glitches")) glitches = false;
    else {
      std::fprintf(stderr, "usage: smooth_bench [--seed S] [--count N]\n");
      return 2;
    }
  }
  using namespace artrack::test;
  std::printf("| clip | act | raw mean / p95 (deg) | look-ahead 3 mean / p95 | causal mean / p95 |\n|---|---|---|---|---|\n");
  int act_fails = 0, excess_fails = 0, jump_fails = 0, confirmed_outliers = 0;
  double worst_excess = 0;
  int worst_jump = 0, glitch_count = 0, glitch_outliers = 0, other_outliers = 0;
  std::string clip_rows;
  for (int c = 0; c < count; ++c) {
    const JumpClip clip = make_jump_clip(seed + static_cast<uint64_t>(c), glitches);
    const Drawn drawn_smooth = run_filter(clip, 3), drawn_causal = run_filter(clip, 0);
    const ClipFigures smooth = clip_figures(clip, drawn_smooth);
    const ClipFigures causal = clip_figures(clip, drawn_causal);
    if (dump)
      for (size_t f = 0; f < clip.frames.size(); ++f) {
        const ClipFrame& fr = clip.frames[f];
        if (!fr.measured) continue;
        const auto deg = [&](const artrack::Pose& p) {
          return artrack::rotation_error_rad(fr.truth.rotation, p.rotation) * 180 / M_PI;
        };
        std::printf("dump %llu %zu act %d tags %d%s%s raw %.3f smooth %.3f (%s) causal %.3f (%s)\n",
                    static_cast<unsigned long long>(seed + c), f, fr.act, fr.tags,
                    fr.jump ? " JUMP" : "", fr.glitch ? " GLITCH" : "", deg(fr.measurement),
                    deg(drawn_smooth.pose[f]),
                    std::string(artrack::track::to_string(drawn_smooth.state[f])).c_str(),
                    deg(drawn_causal.pose[f]),
                    std::string(artrack::track::to_string(drawn_causal.state[f])).c_str());
      }
    for (int a = 0; a < 4; ++a) {
      const ActFigures& s = smooth.acts[a];
      const ActFigures& k = causal.acts[a];
      std::printf("| %llu | %s | %.4f / %.4f | %.4f / %.4f | %.4f / %.4f |\n",
                  static_cast<unsigned long long>(seed + c), JumpClip::kActs[a], s.raw_mean, s.raw_p95,
                  s.drawn_mean, s.drawn_p95, k.drawn_mean, k.drawn_p95);
      if (s.drawn_mean > s.raw_mean || s.drawn_p95 > s.raw_p95) ++act_fails;
    }
    char row[300];
    std::snprintf(row, sizeof row, "| %llu | %.3f | %d | %d of %d | %d of %d | %d | %d |\n",
                  static_cast<unsigned long long>(seed + c), smooth.worst_excess_deg,
                  causal.worst_jump_frames_off, smooth.jump_outliers, smooth.jumps,
                  smooth.glitch_outliers, smooth.glitches, smooth.other_outliers,
                  causal.glitch_outliers);
    clip_rows += row;
    worst_excess = std::max(worst_excess, smooth.worst_excess_deg);
    worst_jump = std::max(worst_jump, causal.worst_jump_frames_off);
    excess_fails += smooth.worst_excess_deg > 0.2;
    jump_fails += causal.worst_jump_frames_off > 1;
    confirmed_outliers += smooth.jump_outliers;
    glitch_count += smooth.glitches;
    glitch_outliers += smooth.glitch_outliers;
    other_outliers += smooth.other_outliers;
  }
  std::printf("\n| clip | worst excess over the measurement, look-ahead 3 (deg) | causal: most frames of one jump drawn > 0.5 deg off | jump frames left outliers (look-ahead) | glitches rejected (look-ahead) | other frames rejected | glitches rejected (causal) |\n|---|---|---|---|---|---|---|\n%s",
              clip_rows.c_str());
  std::printf("\nclips %llu-%llu: acts with smoothed mean or p95 above raw: %d of %d; worst excess %.3f deg "
              "(clips above 0.2: %d); most frames of one jump drawn > 0.5 deg off (causal): %d (clips "
              "above 1: %d); jump frames left outliers: %d; glitches rejected %d of %d; other frames "
              "rejected %d\n",
              static_cast<unsigned long long>(seed), static_cast<unsigned long long>(seed + count - 1),
              act_fails, 4 * count, worst_excess, excess_fails, worst_jump, jump_fails,
              confirmed_outliers, glitch_outliers, glitch_count, other_outliers);
  return 0;
}
