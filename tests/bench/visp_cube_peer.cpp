// The peer for the ViSP cube recording: ViSP's own model-based edge tracker (vpMbEdgeTracker,
// Debian libvisp-mbt-dev) run on mbt/cube with ViSP's files (cube.xml moving-edge settings and
// intrinsics, cube.cao model, cube.0.pos first pose), writing its pose per frame in the layout of
// our poses.csv (frame, rx ry rz as a rotation vector, tx ty tz in metres). scripts/
// compare_cube.py sets our track against it. Built only where libvisp-mbt-dev is installed.
//
//   visp_cube_peer DIR OUT.csv      (DIR: .../ViSP-images/mbt)
#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/core/vpIoTools.h>
#include <visp3/core/vpPoseVector.h>
#include <visp3/core/vpThetaUVector.h>
#include <visp3/io/vpImageIo.h>
#include <visp3/mbt/vpMbEdgeTracker.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: visp_cube_peer MBT_DIR OUT.csv\n";
    return 2;
  }
  const std::string dir = argv[1];
  std::ifstream pos(dir + "/cube.0.pos");
  double v[6];
  for (double& x : v)
    if (!(pos >> x)) {
      std::cerr << dir << "/cube.0.pos: needs tx ty tz theta-u (6 numbers)\n";
      return 2;
    }
  vpImage<unsigned char> image;
  vpMbEdgeTracker tracker;
  tracker.loadConfigFile(dir + "/cube.xml");
  tracker.loadModel(dir + "/cube.cao");
  vpCameraParameters cam;
  tracker.getCameraParameters(cam);
  std::ofstream out(argv[2]);
  out << "frame,rx,ry,rz,tx,ty,tz,ms\n";
  double total_ms = 0;
  int frames = 0;
  for (int f = 0;; ++f) {
    char name[64];
    std::snprintf(name, sizeof name, "/cube/image%04d.pgm", f);
    if (!vpIoTools::checkFilename(dir + name)) break;
    vpImageIo::read(image, dir + name);
    const auto t0 = std::chrono::steady_clock::now();
    if (f == 0) {
      const vpHomogeneousMatrix cMo(vpTranslationVector(v[0], v[1], v[2]),
                                    vpThetaUVector(v[3], v[4], v[5]));
      tracker.initFromPose(image, cMo);
    } else {
      tracker.track(image);
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    total_ms += ms;
    ++frames;
    vpHomogeneousMatrix cMo;
    tracker.getPose(cMo);
    const vpThetaUVector tu(cMo.getRotationMatrix());
    const vpTranslationVector t = cMo.getTranslationVector();
    out << f << ',' << tu[0] << ',' << tu[1] << ',' << tu[2] << ',' << t[0] << ',' << t[1] << ','
        << t[2] << ',' << ms << '\n';
  }
  std::cout << "visp_cube_peer: " << frames << " frames, " << total_ms / frames
            << " ms per frame (vpMbEdgeTracker)\n";
  return frames > 0 ? 0 : 1;
}
