// One entry point over all point solvers, used by `artrack solve` and the pipeline: pick a
// method by name, run it with shared options, get the best pose (and the planar alternative).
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

enum class Method { posit, posit_oi, npl, npl_oi, oi, planar, planar_oi, nll, nll_oi, automatic };

// "posit", "posit+oi", "npl", "npl+oi", "oi", "planar", "planar+oi", "nll", "nll+oi", "auto".
std::optional<Method> method_from_string(std::string_view name);
std::string_view to_string(Method method);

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

struct SolveResult {
  PoseResult best;
  std::optional<PoseResult> alternative;   // planar: the other minimum of the two-fold ambiguity
  Method method_used = Method::automatic;  // what `auto` chose, or the method asked for
};

// Point problems: every method but nll and nll+oi.
SolveResult solve(Method method, std::span<const Vec3> object,
                  std::span<const Vec2> image_normalized, const SolveOptions& options = {});
// Line problems: nll, nll+oi (NLL refined by OI with plane constraints) and auto (= nll+oi).
SolveResult solve_lines(Method method, std::span<const ObjectLine> object,
                        std::span<const ImageLine> image_normalized,
                        const SolveOptions& options = {});

}  // namespace artrack
