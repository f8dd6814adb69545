#include "visp_dots_peer.hpp"

#include <visp3/blob/vpDot2.h>
#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpException.h>
#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/core/vpImageConvert.h>
#include <visp3/core/vpPixelMeterConversion.h>
#include <visp3/core/vpPoint.h>
#include <visp3/vision/vpPose.h>

#include <chrono>

namespace artrack::bench {

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Dementhon's and Lagrange's linear poses, the better refined by virtual visual servoing.
bool dementhon_lagrange_vvs(vpPose& pose, vpHomogeneousMatrix& c_m_o) {
  vpHomogeneousMatrix dementhon, lagrange;
  bool have_dementhon = false, have_lagrange = false;
  try {
    have_dementhon = pose.computePose(vpPose::DEMENTHON, dementhon);
  } catch (const vpException&) {
  }
  try {
    have_lagrange = pose.computePose(vpPose::LAGRANGE, lagrange);
  } catch (const vpException&) {
  }
  if (!have_dementhon && !have_lagrange) return false;
  if (have_dementhon && have_lagrange)
    c_m_o = pose.computeResidual(dementhon) < pose.computeResidual(lagrange) ? dementhon : lagrange;
  else
    c_m_o = have_dementhon ? dementhon : lagrange;
  try {
    return pose.computePose(vpPose::VIRTUAL_VS, c_m_o);
  } catch (const vpException&) {
    return false;
  }
}

}  // namespace

DotsRun run_visp_dots(const DotsSetup& setup, const std::vector<cv::Mat>& gray) {
  DotsRun run;
  if (setup.model.size() != setup.first_px.size() || setup.model.size() < 4) {
    run.error = "vpDot2 peer: needs one first-frame position per model point, 4 or more";
    return run;
  }
  const vpCameraParameters camera(setup.fx, setup.fy, setup.cx, setup.cy);
  std::vector<vpDot2> dots(setup.model.size());
  std::vector<bool> alive(dots.size(), true);
  vpImage<unsigned char> image;
  double track_ms = 0, pose_ms = 0;
  for (size_t f = 0; f < gray.size(); ++f) {
    vpImageConvert::convert(gray[f], image);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::array<double, 2>> centroids(dots.size(), {0, 0});
    bool all = true;
    for (size_t k = 0; k < dots.size(); ++k) {
      if (!alive[k]) {
        all = false;
        continue;
      }
      try {
        if (f == 0)  // vpImagePoint is (row, column)
          dots[k].initTracking(image, vpImagePoint(setup.first_px[k][1], setup.first_px[k][0]));
        else
          dots[k].track(image);
        const vpImagePoint cog = dots[k].getCog();
        centroids[k] = {cog.get_u(), cog.get_v()};
      } catch (const vpException&) {
        alive[k] = false;  // a lost dot stays lost: vpDot2 has no search of its own
        all = false;
      }
    }
    track_ms += ms_since(t0);
    vpHomogeneousMatrix c_m_o;
    bool posed = false;
    if (all) {
      const auto t1 = std::chrono::steady_clock::now();
      vpPose pose;
      for (size_t k = 0; k < dots.size(); ++k) {
        vpPoint p(setup.model[k][0], setup.model[k][1], setup.model[k][2]);
        double x = 0, y = 0;
        vpPixelMeterConversion::convertPoint(camera, centroids[k][0], centroids[k][1], x, y);
        p.set_x(x);
        p.set_y(y);
        pose.addPoint(p);
      }
      posed = dementhon_lagrange_vvs(pose, c_m_o);
      pose_ms += ms_since(t1);
    }
    std::array<double, 12> m{};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) m[static_cast<size_t>(4 * i + j)] = c_m_o[i][j];
    run.poses.push_back(m);
    run.posed.push_back(posed);
    run.dots_px.push_back(centroids);
  }
  const double n = gray.empty() ? 1.0 : static_cast<double>(gray.size());
  run.track_ms_per_frame = track_ms / n;
  run.pose_ms_per_frame = pose_ms / n;
  return run;
}

}  // namespace artrack::bench
