// One entry point over all solvers, used by `artrack solve` and the pipeline: pick a method by
// name, run it with shared options, get the best pose (with the planar alternative) in the
// shape every solver returns (PoseResult; `method` says which method produced it).
#pragma once

#include <optional>
#include <span>
#include <string_view>

#include "artrack/core/nll.hpp"
#include "artrack/core/npl.hpp"
#include "artrack/core/oi.hpp"
#include "artrack/core/planar.hpp"
#include "artrack/core/pose_result.hpp"
#include "artrack/core/posit.hpp"

namespace artrack {

struct SolveOptions {
  PositOptions posit;
  NplOptions npl;
  OiOptions oi;
  PlanarOptions planar;
  // auto: POSIT's pose is trusted as OI's start only when the depths it finds vary by less
  // than this fraction of the nearest depth (object-like scenes, paper 002 sec. 14); wider
  // depth ranges (paper 000's Point Simulation) go to NPL, where POSIT may land wrong.
  double auto_max_relative_depth_range = 1.0;
};

// Point problems: every method but nll and nll+oi. The input is checked once (check_points),
// whichever solvers run. method: what `auto` chose, or the method asked for.
PoseResult solve(Method method, std::span<const Vec3> object,
                 std::span<const Vec2> image_normalized, const SolveOptions& options = {});
// Line problems: nll, nll+oi (NLL refined by OI with plane constraints) and auto (= nll+oi).
PoseResult solve_lines(Method method, std::span<const ObjectLine> object,
                       std::span<const ImageLine> image_normalized,
                       const SolveOptions& options = {});

}  // namespace artrack
