#include "visp_peer.hpp"

#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/core/vpImageConvert.h>
#include <visp3/core/vpThetaUVector.h>
#include <visp3/mbt/vpMbEdgeTracker.h>

#include <chrono>
#include <fstream>

namespace artrack::bench {

PeerRun run_visp_edge_tracker(const std::string& mbt_dir, const std::vector<cv::Mat>& gray) {
  PeerRun run;
  std::ifstream pos(mbt_dir + "/cube.0.pos");
  double v[6];
  for (double& x : v)
    if (!(pos >> x)) {
      run.error = mbt_dir + "/cube.0.pos: needs tx ty tz theta-u (6 numbers)";
      return run;
    }
  vpMbEdgeTracker tracker;
  tracker.loadConfigFile(mbt_dir + "/cube.xml");  // moving-edge settings and intrinsics
  tracker.loadModel(mbt_dir + "/cube.cao");
  vpImage<unsigned char> image;
  double ms = 0;
  for (size_t f = 0; f < gray.size(); ++f) {
    vpImageConvert::convert(gray[f], image);
    const auto t0 = std::chrono::steady_clock::now();
    if (f == 0)
      tracker.initFromPose(image, vpHomogeneousMatrix(vpTranslationVector(v[0], v[1], v[2]),
                                                      vpThetaUVector(v[3], v[4], v[5])));
    else
      tracker.track(image);
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    vpHomogeneousMatrix cMo;
    tracker.getPose(cMo);
    std::array<double, 12> m;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) m[4 * i + j] = cMo[i][j];
    run.poses.push_back(m);
  }
  run.ms_per_frame = gray.empty() ? 0 : ms / static_cast<double>(gray.size());
  return run;
}

}  // namespace artrack::bench
