// One entry point over all solvers, used by `artrack solve` and the pipeline: pick a method by
// name, run it with shared options, get the best pose (with the planar alternative) in the
// shape every solver returns (PoseResult; `method` says which method produced it).
#pragma once

#include <string>

#include <optional>
#include <span>
#include <string_view>

#include "artrack/core/nll.hpp"
#include "artrack/core/npl.hpp"
#include "artrack/core/oi.hpp"
#include "artrack/core/planar.hpp"
#include "artrack/core/camera.hpp"
#include "artrack/core/pose_result.hpp"
#include "artrack/core/posit.hpp"

namespace artrack {

// At what image noise solve() gives each ok result its covariance (PoseResult::covariance).
struct CovarianceOptions {
  // Set: the noise is isotropic in this camera's pixels (a detector's corners), and the
  // Jacobian goes through its fx, fy and distortion (pose_covariance_px); null: isotropic in
  // normalized coordinates. Must outlive the solve() call.
  const Camera* camera = nullptr;
  // The per-coordinate noise (pixels with `camera`, else normalized units). 0: estimated from
  // the result's own residual over 2N - 6 degrees of freedom (noise_from_residual). A stated
  // noise is needed where the fit is exact (noise-free data: the residual estimate is 0 and
  // the covariance is left NaN), and is the better choice for a single tag: four corners
  // leave 2 degrees of freedom, so one frame's estimate of sigma^2 is exponentially
  // distributed about the truth (1 frame in 20 under a twentieth of it).
  double noise = 0;

  // noise finite and >= 0, the reason naming it ("noise must be finite and >= 0 (got -1)").
  bool is_valid(std::string* why = nullptr) const;
};

struct SolveOptions {
  PositOptions posit;
  NplOptions npl;
  OiOptions oi;
  PlanarOptions planar;
  // auto: POSIT's pose is trusted as OI's start only when the depths it finds vary by less
  // than this fraction of the nearest depth (object-like scenes, DeMenthon & Davis 1995 sec. 14);
  // wider depth ranges (Ansar & Daniilidis 2003's Point Simulation) go to NPL, where POSIT may land
  // wrong.
  double auto_max_relative_depth_range = 1.0;
  CovarianceOptions covariance;

  // Every part in range, the reason naming the part and its field ("oi.max_iterations must be
  // >= 1 (got 0)"). The solvers refuse their own options out of range (invalid_input).
  bool is_valid(std::string* why = nullptr) const;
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
