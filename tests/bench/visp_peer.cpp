#include "visp_peer.hpp"

#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/core/vpImageConvert.h>
#include <visp3/core/vpThetaUVector.h>
#include <visp3/core/vpException.h>
#include <visp3/mbt/vpMbEdgeTracker.h>
#include <visp3/mbt/vpMbGenericTracker.h>
#if defined(VISP_HAVE_MODULE_KLT)
#include <visp3/klt/vpKltOpencv.h>
#endif

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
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

namespace {

GenericRun run_generic(const GenericSetup& setup, const std::vector<cv::Mat>& gray, int type) {
  GenericRun run;
  vpMbGenericTracker tracker(1, type);
  vpMe me;
  me.setMaskSize(5);
  me.setMaskNumber(180);
  me.setRange(7);
  me.setThreshold(5000);
  me.setMu1(0.5);
  me.setMu2(0.5);
  me.setSampleStep(4);
  if (type & vpMbGenericTracker::EDGE_TRACKER) tracker.setMovingEdge(me);
#if defined(VISP_HAVE_MODULE_KLT) && (defined(VISP_HAVE_OPENCV) && (VISP_HAVE_OPENCV_VERSION >= 0x020100))
  if (type & vpMbGenericTracker::KLT_TRACKER) {
    vpKltOpencv klt;
    klt.setMaxFeatures(300);
    klt.setWindowSize(5);
    klt.setQuality(0.015);
    klt.setMinDistance(8);
    klt.setHarrisFreeParameter(0.01);
    klt.setBlockSize(3);
    klt.setPyramidLevels(3);
    tracker.setKltOpencv(klt);
    tracker.setKltMaskBorder(5);
  }
#endif
  tracker.setCameraParameters(vpCameraParameters(setup.fx, setup.fy, setup.cx, setup.cy));
  tracker.setAngleAppear(vpMath::rad(65));
  tracker.setAngleDisappear(vpMath::rad(75));
  tracker.setNearClippingDistance(0.05);
  tracker.setFarClippingDistance(2.0);
  tracker.setClipping(tracker.getClipping() | vpPolygon3D::FOV_CLIPPING);
  // loadModel prints the model's counts on stdout: kept out of the benchmark's table.
  std::fflush(stdout);
  const int saved = dup(1);
  const int null = open("/dev/null", O_WRONLY);
  if (null >= 0) dup2(null, 1);
  try {
    tracker.loadModel(setup.cao_file);
  } catch (const vpException& e) {
    run.error = setup.cao_file + ": " + e.getMessage();
  }
  std::fflush(stdout);
  if (saved >= 0) dup2(saved, 1);
  if (saved >= 0) close(saved);
  if (null >= 0) close(null);
  if (!run.error.empty()) return run;
  vpHomogeneousMatrix c_m_o;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) c_m_o[i][j] = setup.initial[static_cast<size_t>(4 * i + j)];
  vpImage<unsigned char> image;
  double ms = 0;
  for (size_t f = 0; f < gray.size(); ++f) {
    vpImageConvert::convert(gray[f], image);
    const auto t0 = std::chrono::steady_clock::now();
    bool failed = false;
    try {
      if (f == 0) tracker.initFromPose(image, c_m_o);
      if (f > 0 || setup.track_first_frame) tracker.track(image);
    } catch (const vpException&) {
      failed = true;
    }
    const double frame_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ms += frame_ms;
    run.frame_ms.push_back(frame_ms);
    vpHomogeneousMatrix pose;
    tracker.getPose(pose);
    std::array<double, 12> m;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) m[static_cast<size_t>(4 * i + j)] = pose[i][j];
    run.poses.push_back(m);
    run.failed.push_back(failed);
  }
  run.ms_per_frame = gray.empty() ? 0 : ms / static_cast<double>(gray.size());
  return run;
}

}  // namespace

GenericRun run_visp_generic_edge_tracker(const GenericSetup& setup, const std::vector<cv::Mat>& gray) {
  return run_generic(setup, gray, vpMbGenericTracker::EDGE_TRACKER);
}

#if defined(VISP_HAVE_MODULE_KLT) && (defined(VISP_HAVE_OPENCV) && (VISP_HAVE_OPENCV_VERSION >= 0x020100))
GenericRun run_visp_generic_klt_tracker(const GenericSetup& setup, const std::vector<cv::Mat>& gray) {
  return run_generic(setup, gray, vpMbGenericTracker::KLT_TRACKER);
}
GenericRun run_visp_generic_hybrid_tracker(const GenericSetup& setup, const std::vector<cv::Mat>& gray) {
  return run_generic(setup, gray, vpMbGenericTracker::EDGE_TRACKER | vpMbGenericTracker::KLT_TRACKER);
}
#else
GenericRun run_visp_generic_klt_tracker(const GenericSetup&, const std::vector<cv::Mat>&) {
  GenericRun run;
  run.error = "this ViSP has no KLT tracker (built without its klt module or OpenCV)";
  return run;
}
GenericRun run_visp_generic_hybrid_tracker(const GenericSetup& setup, const std::vector<cv::Mat>& gray) {
  return run_visp_generic_klt_tracker(setup, gray);
}
#endif

}  // namespace artrack::bench
