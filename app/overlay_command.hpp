// `artrack overlay`: the main job. Recorded video in; detection, correspondence, pose and OI
// refinement per target; OSMesa rendering of the scene's virtual objects composited onto every
// frame; a video, a pose log (CSV) and a frame-timing report (JSON) out.
#pragma once

#include <string>

#include "artrack/detect/apriltag_detector.hpp"

namespace artrack::app {

struct OverlayOptions {
  std::string video, calib, scene;  // empty: the bundled sample in data/sample
  std::string out = "out/overlay.mp4";
  std::string poses = "out/poses.csv";
  std::string timing = "out/timing.json";
  long first_frame = 0;  // decoded-frame index range [first, last); last < 0: to the end
  long last_frame = -1;
  std::string codec = "mp4v";
  detect::AprilTagOptions detector;
  bool progress = true;
  bool pipelined = true;  // false: every stage on one thread, one frame at a time
  int queue_capacity = 4;
  std::string gl_backend = "osmesa";  // or "egl" (surfaceless)
  // > 0: each point target's row carries NPL's predicted error at this image noise (pixels,
  // paper 000 sec. 3.2, lambda = 2), the bound on |x_e| / |x| of the linear solution.
  double assumed_noise_px = 0;
  bool draw_evidence = false;  // mark the edge points each edge-tracked pose rests on
};

int run_overlay(const OverlayOptions& options);

}  // namespace artrack::app
