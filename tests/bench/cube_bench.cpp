// ViSP's mbt/cube recording (Debian visp-images-data, GPL-2, read in place): artrack's
// corner_object tracker in three configurations (corners by the POS-deformation correspondence
// + OI; corners refined on the outline edges; outline edges alone) beside the peer, ViSP's own
// model-based edge tracker (vpMbEdgeTracker with ViSP's cube.xml settings and cube.cao model),
// all from ViSP's first pose (cube.0.pos), on the same frames in the same run.
//
// There is no ground truth: each pose is scored against the image alone, the same way for all
// (the projected silhouette's mean distance to the frame's Canny edges, capped at 10 px; no
// tracker computes it), and against the peer (mean distance of the 8 projected corners).
//
//   cube_bench [--mbt DIR] [--repeats N] [--peer-out visp.csv]   (timing: best of N, default 3)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "artrack/core/metrics.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/detect/chessboard.hpp"
#include "artrack/detect/edges.hpp"
#include "common/silhouette.hpp"
#include "artrack/track/object_tracker.hpp"
#include "pipeline/scene.hpp"
#include "visp_peer.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using artrack::Pose;
using artrack::Vec2;
using artrack::Vec3;
const std::string kData = ARTRACK_DATA_DIR;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct Track {
  std::vector<bool> ok;
  std::vector<Pose> pose;
  double ms_per_frame = 0;
};

double corner_distance_px(const artrack::Camera& camera, const Pose& a, const Pose& b,
                          const std::vector<Vec3>& corners) {
  double sum = 0;
  for (const Vec3& c : corners) sum += (camera.project(a * c) - camera.project(b * c)).norm();
  return sum / static_cast<double>(corners.size());
}

}  // namespace

int main(int argc, char** argv) {
  std::string mbt = "/usr/share/visp-images-data/ViSP-images/mbt";
  std::string peer_out;
  int repeats = 3;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--mbt") && i + 1 < argc) {
      mbt = argv[++i];
    } else if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--peer-out") && i + 1 < argc) {
      peer_out = argv[++i];
    } else {
      std::fprintf(stderr, "usage: cube_bench [--mbt DIR] [--repeats N] [--peer-out visp.csv]\n");
      return 2;
    }
  }
  std::vector<cv::Mat> frames;
  for (int f = 0;; ++f) {
    char name[64];
    std::snprintf(name, sizeof name, "/cube/image%04d.pgm", f);
    cv::Mat gray = cv::imread(mbt + name, cv::IMREAD_GRAYSCALE);
    if (gray.empty()) break;
    frames.push_back(gray);
  }
  if (frames.empty()) {
    std::fprintf(stderr, "cube_bench: no frames under %s/cube (Debian visp-images-data)\n",
                 mbt.c_str());
    return 2;
  }
  std::string error;
  const auto scene = artrack::app::load_scene(kData + "/visp_cube/scene.json", &error);
  const auto calib = artrack::detect::load_calibration(kData + "/visp_cube/calib.yml", &error);
  if (!scene || !calib) {
    std::fprintf(stderr, "cube_bench: %s\n", error.c_str());
    return 2;
  }
  const artrack::detect::TargetModel& cube = scene->targets.at(0).model;
  const size_t n = frames.size();

  // The peer.
  artrack::bench::PeerRun visp = artrack::bench::run_visp_edge_tracker(mbt, frames);
  for (int rep = 1; rep < repeats && visp.error.empty(); ++rep) {  // best time of the repeats
    const artrack::bench::PeerRun again = artrack::bench::run_visp_edge_tracker(mbt, frames);
    visp.ms_per_frame = std::min(visp.ms_per_frame, again.ms_per_frame);
  }
  if (!visp.error.empty()) {
    std::fprintf(stderr, "cube_bench: %s\n", visp.error.c_str());
    return 2;
  }
  Track peer;
  peer.ms_per_frame = visp.ms_per_frame;
  std::ofstream out;
  if (!peer_out.empty()) {
    out.open(peer_out);
    out << "frame,rx,ry,rz,tx,ty,tz\n";
    out.precision(9);
  }
  for (size_t f = 0; f < n; ++f) {
    const auto& m = visp.poses[f];
    artrack::Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r(i, j) = m[4 * i + j];
    peer.pose.emplace_back(r, Vec3(m[3], m[7], m[11]));
    peer.ok.push_back(true);
    if (out) {
      const Vec3 rv = artrack::rodrigues_from_rotation(r);
      out << f << ',' << rv.x() << ',' << rv.y() << ',' << rv.z() << ',' << m[3] << ',' << m[7]
          << ',' << m[11] << '\n';
    }
  }

  // Ours: the detection each configuration needs (corners, the smoothed frame) and the tracker.
  struct Config {
    const char* name;
    bool points;
    artrack::track::TrackingOptions::Edges edges;
    artrack::track::TrackingOptions::EdgePose pose = artrack::track::TrackingOptions::EdgePose::oi;
  };
  using E = artrack::track::TrackingOptions::Edges;
  const Config configs[] = {{"corners (match+oi)", true, E::none},
                            {"corners + outline edges", true, E::outline},
                            {"outline edges (edges+oi)", false, E::outline},
                            {"all visible edges", false, E::all},
                            {"outline edges, pose by NLL", false, E::outline,
                             artrack::track::TrackingOptions::EdgePose::nll}};
  std::vector<cv::Mat> distance(n);
  for (size_t f = 0; f < n; ++f) distance[f] = artrack::testing::edge_distance(frames[f]);
  std::vector<double> peer_silhouette(n);
  for (size_t f = 0; f < n; ++f)
    peer_silhouette[f] =
        artrack::testing::silhouette_px(calib->camera, peer.pose[f], cube.points, distance[f]);
  // ViSP's own track is taken as the reference over frames 0-186 (after them it drifts: its
  // silhouette leaves the cube's edges).
  constexpr size_t kReferenceFrames = 187;
  auto report = [&](const char* name, const Track& t, bool is_peer) {
    int ok = 0, agree = 0, disagree = 0, closer = 0, agree_early = 0;
    double silhouette = 0;
    for (size_t f = 0; f < n; ++f) {
      if (!t.ok[f]) continue;
      ++ok;
      const double s =
          artrack::testing::silhouette_px(calib->camera, t.pose[f], cube.points, distance[f]);
      silhouette += s;
      if (corner_distance_px(calib->camera, t.pose[f], peer.pose[f], cube.points) <= 3.0) {
        ++agree;
        agree_early += f < kReferenceFrames;
      } else {
        ++disagree;
        closer += s < peer_silhouette[f];
      }
    }
    char split[32] = "-";
    if (!is_peer) std::snprintf(split, sizeof split, "%d of %d", closer, disagree);
    char early[32] = "-";
    if (!is_peer) std::snprintf(early, sizeof early, "%d/%zu", agree_early, std::min(n, kReferenceFrames));
    std::printf("%-28s %4d/%zu %12s %10.2f %10.3f   %-9s %s\n", name, ok, n,
                is_peer ? "-" : std::to_string(agree).c_str(), ok ? silhouette / ok : 10.0,
                t.ms_per_frame, split, early);
  };
  std::printf("ViSP mbt/cube, %zu frames, 640x480; silhouette: mean distance of the projected\n"
              "outline to the frame's Canny edges (px, capped at 10; lower is closer to the\n"
              "image); agree: frames within 3 px (mean corner distance) of ViSP's pose;\n"
              "closer: of the other frames, those where our silhouette is the closer one\n\n",
              n);
  std::printf("%-28s %9s %12s %10s %10s   %-9s %s\n", "tracker", "accepted", "agree(ViSP)",
              "silhouette", "ms/frame", "closer", "agree 0-186");
  for (const Config& c : configs) {
    artrack::track::TrackingOptions tracking = scene->targets.at(0).tracking;
    tracking.use_points = c.points;
    tracking.edges = c.edges;
    tracking.edge_pose = c.pose;
    Track t;
    for (int rep = 0; rep < repeats; ++rep) {  // the same track each time; the best time kept
      artrack::track::ObjectTracker tracker(cube, tracking, calib->camera);
      artrack::track::TargetState state = tracker.initial_state();
      Track run;
      double ms = 0;
      for (size_t f = 0; f < n; ++f) {
        const auto t0 = Clock::now();
        // Corners and edges are searched by the tracker around the predicted cube.
        const artrack::track::ObjectTrack r = tracker.track(state, {}, &frames[f]);
        ms += ms_since(t0);
        run.ok.push_back(r.status == artrack::track::TargetStatus::ok);
        run.pose.push_back(r.cam_from_target);
      }
      run.ms_per_frame = ms / static_cast<double>(n);
      if (rep == 0 || run.ms_per_frame < t.ms_per_frame) t = std::move(run);
    }
    report(c.name, t, false);
  }
  report("ViSP vpMbEdgeTracker (peer)", peer, true);
  return 0;
}
