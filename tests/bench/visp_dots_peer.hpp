// ViSP's blob tracker and point pose on a sequence of frames, behind a plain interface (ViSP
// 3.5's headers do not compile as C++20: visp_dots_peer.cpp alone is built as C++17).
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace artrack::bench {

// One vpDot2 per model point, started at first_px (pixels, x right, y down, pixel centres at
// integer coordinates) in the first frame and tracked from frame to frame; each frame's dot
// centroids give the pose by vpPose on the model points (object frame, any units).
struct DotsSetup {
  std::vector<std::array<double, 3>> model;
  std::vector<std::array<double, 2>> first_px;  // one per model point, in the same order
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

struct DotsRun {
  std::vector<std::array<double, 12>> poses;  // cam_from_object, row-major 3x4, per frame
  std::vector<bool> posed;                    // every dot tracked and vpPose returned a pose
  std::vector<std::vector<std::array<double, 2>>> dots_px;  // the dots' centroids per frame
  double track_ms_per_frame = 0;  // vpDot2 (initTracking on the first frame, track() after)
  double pose_ms_per_frame = 0;   // vpPose
  std::string error;
};

// The pose: ViSP's linear Dementhon and Lagrange solutions (the planar variants for coplanar
// points), the one with the smaller residual refined by virtual visual servoing (Marchand &
// Chaumette 2002), every frame on its own: what ViSP 3.6 names DEMENTHON_LAGRANGE_VIRTUAL_VS,
// written out here since ViSP 3.5 has no such method.
DotsRun run_visp_dots(const DotsSetup& setup, const std::vector<cv::Mat>& gray);

}  // namespace artrack::bench
