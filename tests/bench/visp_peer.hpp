// ViSP's model-based edge tracker on a sequence of frames, behind a plain interface: ViSP 3.5's
// headers do not compile as C++20, so visp_peer.cpp alone is built as C++17.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace artrack::bench {

struct PeerRun {
  std::vector<std::array<double, 12>> poses;  // cam_from_object, row-major 3x4, per frame
  double ms_per_frame = 0;                    // track() (initFromPose on frame 0)
  std::string error;
};

// mbt_dir holds cube.xml, cube.cao and cube.0.pos (tx ty tz theta-u), as ViSP ships them.
PeerRun run_visp_edge_tracker(const std::string& mbt_dir, const std::vector<cv::Mat>& gray);

}  // namespace artrack::bench
