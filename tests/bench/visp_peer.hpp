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

// ViSP's vpMbGenericTracker with moving edges only (EDGE_TRACKER), set up in code with the
// moving-edge settings of ViSP's own cube.xml (mask 5 x 180, range 7, threshold 5000, mu 0.5,
// sample step 4; faces appear at 65 and disappear at 75 degrees), a .cao model, a pinhole camera
// and the first frame's pose. A frame where track() throws (too few moving edges) counts as not
// posed (failed[f]); the tracker goes on from its last pose.
struct GenericSetup {
  std::string cao_file;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::array<double, 12> initial{};  // cam_from_object, row-major 3x4
  // Frame 0: initFromPose and then track() on it too, so that its pose is the tracker's own
  // (false: frame 0's pose is the initial pose as given).
  bool track_first_frame = false;
};
struct GenericRun : PeerRun {
  std::vector<bool> failed;
  std::vector<double> frame_ms;  // each frame's initFromPose or track(), milliseconds
};
GenericRun run_visp_generic_edge_tracker(const GenericSetup& setup, const std::vector<cv::Mat>& gray);

// The same tracker following KLT points on the model's faces (KLT_TRACKER), and the hybrid of
// moving edges and KLT points (EDGE_TRACKER | KLT_TRACKER), with ViSP's usual KLT settings (its
// mbt tutorials' and cube.xml's: at most 300 features, window 5, quality 0.015, minimum
// distance 8, Harris parameter 0.01, block size 3, 3 pyramid levels; faces' mask eroded by 5
// pixels) and, for the hybrid, the moving-edge settings above. Empty runs with `error` set
// where this ViSP was built without its KLT module (OpenCV).
GenericRun run_visp_generic_klt_tracker(const GenericSetup& setup, const std::vector<cv::Mat>& gray);
GenericRun run_visp_generic_hybrid_tracker(const GenericSetup& setup, const std::vector<cv::Mat>& gray);

}  // namespace artrack::bench
