// Rendered dot targets with exact ground truth (tests/common/dot_scenes.hpp): flat 4- and
// 5-dot plates, a 3 x 4 grid with one dot missing, and a 3D constellation of light sources,
// among 0 to 100 spurious bright spots, with random blur, noise and camera paths drawn from the
// seed; and for every seed, a die (72 pips on six faces, the cube's 24 rotations declared) in
// the same clutter. Each sequence is tracked from its blobs without a first pose (the flat
// plates and the die) and from its first pose (every target), and scored per target kind:
// frames in view, drawn within 2 px (the die: modulo its symmetries), drawn wrong (beyond 5 px;
// the goal is 0), uncertain, and the worst whole-frame search time.
//
//   dots_bench [--seed S] [--count N] [--die] [--verbose] [--untimed] [--bases B]
//     sequences S .. S+N-1 (default 1000, 40); --die: the die's rows only; --verbose: a line
//     a frame; --untimed: the whole-frame search bounded by its count of bases, not by the
//     clock (search_budget_ms 0, as object_bench's --untimed): the same figures on any machine
//     under any load (the search times are still printed, but bound nothing); --bases B: that
//     count B instead of 60000 (a smaller one stands for a slower or loaded machine)
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <random>
#include <string>

#include "common/dot_scenes.hpp"

using namespace artrack::testing;

int main(int argc, char** argv) {
  unsigned seed = 1000;
  int count = 40;
  bool verbose = false, die_only = false;
  double budget_ms = 30;
  long bases = 60'000;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
      seed = static_cast<unsigned>(std::strtoul(argv[++i], nullptr, 10));
    } else if (!std::strcmp(argv[i], "--count") && i + 1 < argc) {
      count = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--verbose")) {
      verbose = true;
    } else if (!std::strcmp(argv[i], "--die")) {
      die_only = true;
    } else if (!std::strcmp(argv[i], "--untimed")) {
      budget_ms = 0;
    } else if (!std::strcmp(argv[i], "--bases") && i + 1 < argc) {
      bases = std::max(1L, std::atol(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: dots_bench [--seed S] [--count N] [--die] [--verbose] [--untimed] [--bases B]\n");
      return 2;
    }
  }
  struct Row {
    DotFigures sum;
    int sequences = 0;
  };
  std::map<std::string, Row> rows;
  auto add = [&](const std::string& key, const DotFigures& f) {
    Row& r = rows[key];
    ++r.sequences;
    r.sum.frames += f.frames;
    r.sum.in_view += f.in_view;
    r.sum.drawn += f.drawn;
    r.sum.uncertain += f.uncertain;
    r.sum.right_in_view += f.right_in_view;
    r.sum.wrong_drawn += f.wrong_drawn;
    r.sum.worst_search_ms = std::max(r.sum.worst_search_ms, f.worst_search_ms);
    r.sum.worst_right_px = std::max(r.sum.worst_right_px, f.worst_right_px);
    r.sum.mean_ms += f.mean_ms;
  };
  const DotTarget kinds[] = {DotTarget::plate4, DotTarget::plate5, DotTarget::plate_grid,
                             DotTarget::constellation};
  for (int k = 0; k < count; ++k) {
    std::mt19937 rng(seed + static_cast<unsigned>(k));
    std::uniform_real_distribution<double> unit(0, 1);
    DotScene scene;
    scene.seed = seed + static_cast<unsigned>(k);
    scene.target = kinds[k % 4];
    scene.spurious = static_cast<int>(unit(rng) * 101);
    scene.blur_px = 0.5 + unit(rng);
    scene.noise_grey = 1 + 5 * unit(rng);
    scene.frames = 30;
    {
      // The die, in this seed's clutter (the same spots, background, blur and noise).
      DotScene die = scene;
      die.target = DotTarget::die;
      const DotSequence d = render_dots(die);
      if (verbose)
        std::printf("seed %u: die, %d spurious, blur %.2f px, noise %.1f\n no first pose:\n",
                    die.seed, die.spurious, die.blur_px, die.noise_grey);
      add("die (no first pose)", track_dots(d, false, budget_ms, verbose, bases));
      if (verbose) std::printf(" first pose:\n");
      add("die (first pose)", track_dots(d, true, budget_ms, verbose, bases));
    }
    if (die_only) continue;
    const DotSequence s = render_dots(scene);
    const std::string name = to_string(scene.target);
    if (verbose)
      std::printf("seed %u: %s, %d spurious, blur %.2f px, noise %.1f\n", scene.seed, name.c_str(),
                  scene.spurious, scene.blur_px, scene.noise_grey);
    if (scene.target != DotTarget::constellation) {
      if (verbose) std::printf(" no first pose:\n");
      add(name + " (no first pose)", track_dots(s, false, budget_ms, verbose, bases));
    }
    if (verbose) std::printf(" first pose:\n");
    add(name + " (first pose)", track_dots(s, true, budget_ms, verbose, bases));
  }
  std::printf("dots_bench: seeds %u-%u (%d sequences of 30 frames, 640x480)%s\n", seed,
              seed + static_cast<unsigned>(count) - 1, count,
              budget_ms > 0 ? "" : (", untimed (search bounded by " + std::to_string(bases) + " bases)").c_str());
  std::printf("%-28s %5s %8s %14s %11s %10s %11s %10s\n", "target", "seqs", "in view",
              "right drawn", "wrong drawn", "uncertain", "worst right", "search max");
  for (const auto& [key, r] : rows) {
    const DotFigures& f = r.sum;
    std::printf("%-28s %5d %8d %7d (%3.0f%%) %11d %10d %8.2f px %7.1f ms\n", key.c_str(),
                r.sequences, f.in_view, f.right_in_view,
                f.in_view > 0 ? 100.0 * f.right_in_view / f.in_view : 0.0, f.wrong_drawn,
                f.uncertain, f.worst_right_px, f.worst_search_ms);
  }
  return 0;
}
