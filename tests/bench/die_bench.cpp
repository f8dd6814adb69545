// ViSP's cube/ recording (Debian visp-images-data, GPL-2, read in place; a black die with 12
// white pips on each face, 80 frames, 384x288): artrack's spot tracker on the die's measured
// pips (data/visp_die/scene_pips.json) without a first pose and from the first pose, artrack's
// edge tracker (data/visp_die/scene_prior.json), and the peer, ViSP's vpMbGenericTracker on
// moving edges with mbt/cube.cao (the same 84 mm cube) from the same first pose, in one run.
//
// There is no ground truth pose. Each pose is scored against the image: its pips (those of the
// faces it turns within 65 degrees of the line of sight, inside the image) are projected, and
// each takes the distance to the nearest pip centroid the blob detector found in the frame
// (detect::detect_blobs), capped at kCapPx; the frame is within 2 px when the mean is. The
// die's pattern is the same on every face and invariant under its rotations, so the score is
// the same for every symmetric image of a pose (the pose modulo the symmetries).
//
//   die_bench [--dir DIR] [--mbt DIR] [--verbose]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "artrack/detect/blobs.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/track/object_tracker.hpp"
#include "pipeline/scene.hpp"
#include "visp_peer.hpp"

namespace {

using artrack::Pose;
using artrack::Vec2;
using artrack::Vec3;
const std::string kData = ARTRACK_DATA_DIR;
constexpr double kCapPx = 10;      // a pip with no centroid near it counts this far off
constexpr double kWithinPx = 2;    // a frame within this (mean) is where the pips are
constexpr double kSeenDeg = 65;    // faces scored: seen within this of the line of sight

struct Row {
  std::string name;
  std::vector<bool> posed, uncertain;
  std::vector<Pose> pose;
};

}  // namespace

int main(int argc, char** argv) {
  std::string dir = "/usr/share/visp-images-data/ViSP-images/cube";
  std::string mbt = "/usr/share/visp-images-data/ViSP-images/mbt";
  bool verbose = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--dir") && i + 1 < argc) {
      dir = argv[++i];
    } else if (!std::strcmp(argv[i], "--mbt") && i + 1 < argc) {
      mbt = argv[++i];
    } else if (!std::strcmp(argv[i], "--verbose")) {
      verbose = true;
    } else {
      std::fprintf(stderr, "usage: die_bench [--dir DIR] [--mbt DIR] [--verbose]\n");
      return 2;
    }
  }
  std::vector<cv::Mat> frames;
  for (int f = 0;; ++f) {
    char name[64];
    std::snprintf(name, sizeof name, "/image.%04d.pgm", f);
    cv::Mat gray = cv::imread(dir + name, cv::IMREAD_GRAYSCALE);
    if (gray.empty()) break;
    frames.push_back(gray);
  }
  if (frames.empty()) {
    std::fprintf(stderr, "die_bench: no frames under %s (Debian visp-images-data)\n", dir.c_str());
    return 77;
  }
  std::string error;
  const auto pips = artrack::app::load_scene(kData + "/visp_die/scene_pips.json", &error);
  const auto edges = pips ? artrack::app::load_scene(kData + "/visp_die/scene_prior.json", &error)
                          : std::nullopt;
  const auto calib = artrack::detect::load_calibration(kData + "/visp_die/calib.yml", &error);
  if (!pips || !edges || !calib) {
    std::fprintf(stderr, "die_bench: %s\n", error.c_str());
    return 2;
  }
  const artrack::Camera& camera = calib->camera;
  const artrack::detect::TargetModel& die = pips->targets.at(0).model;
  const Pose first = *edges->targets.at(0).tracking.initial_cam_from_target;
  const size_t n = frames.size();
  std::vector<std::vector<cv::Point2d>> blobs(n);
  for (size_t f = 0; f < n; ++f) blobs[f] = artrack::detect::detect_blobs(frames[f]);

  auto run = [&](const char* name, const artrack::detect::TargetModel& model,
                 artrack::track::TrackingOptions options, bool use_blobs) {
    Row row{name, {}, {}, {}};
    artrack::track::ObjectTracker tracker(model, options, camera);
    artrack::track::TargetState state = tracker.initial_state();
    for (size_t f = 0; f < n; ++f) {
      const artrack::track::ObjectTrack r =
          tracker.track(state, use_blobs ? blobs[f] : std::vector<cv::Point2d>{}, &frames[f]);
      const bool ok = r.status == artrack::track::TargetStatus::ok;
      row.posed.push_back(ok && !r.uncertain);
      row.uncertain.push_back(ok && r.uncertain);
      row.pose.push_back(r.cam_from_target);
    }
    return row;
  };
  std::vector<Row> rows;
  artrack::track::TrackingOptions pip_options = pips->targets.at(0).tracking;
  rows.push_back(run("artrack pips, no first pose", die, pip_options, true));
  pip_options.initial_cam_from_target = first;
  rows.push_back(run("artrack pips, first pose", die, pip_options, true));
  rows.push_back(run("artrack outline edges, first pose", edges->targets.at(0).model,
                     edges->targets.at(0).tracking, false));

  artrack::bench::GenericSetup setup;
  setup.cao_file = mbt + "/cube.cao";
  setup.fx = camera.fx;
  setup.fy = camera.fy;
  setup.cx = camera.cx;
  setup.cy = camera.cy;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) setup.initial[static_cast<size_t>(4 * i + j)] = first.rotation(i, j);
    setup.initial[static_cast<size_t>(4 * i + 3)] = first.translation(i);
  }
  const artrack::bench::GenericRun visp = artrack::bench::run_visp_generic_edge_tracker(setup, frames);
  if (!visp.error.empty()) {
    std::fprintf(stderr, "die_bench: %s\n", visp.error.c_str());
    return 2;
  }
  Row peer{"ViSP vpMbGenericTracker (edges)", {}, {}, {}};
  for (size_t f = 0; f < n; ++f) {
    const auto& m = visp.poses[f];
    artrack::Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r(i, j) = m[static_cast<size_t>(4 * i + j)];
    peer.pose.emplace_back(r, Vec3(m[3], m[7], m[11]));
    peer.posed.push_back(!visp.failed[f]);
    peer.uncertain.push_back(false);
  }
  rows.push_back(peer);

  // Faces of the pip model (rings of pips) and their outward normals, for which pips a pose
  // shows.
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : die.points) centroid += p / static_cast<double>(die.points.size());
  auto pip_error = [&](const Pose& pose, size_t f) {
    double sum = 0;
    int count = 0;
    for (const auto& face : die.faces) {
      Vec3 c = Vec3::Zero();
      for (int k : face) c += die.points[k] / static_cast<double>(face.size());
      const Vec3 normal = (c - centroid).normalized();
      const Vec3 cc = pose * c;
      if (!(cc.z() > 0) ||
          -(pose.rotation * normal).dot(cc.normalized()) < std::cos(kSeenDeg * M_PI / 180))
        continue;
      for (int k : face) {
        const Vec3 q = pose * die.points[k];
        if (!(q.z() > 0)) continue;
        const Vec2 px = camera.project(q);
        if (px.x() < 0 || px.y() < 0 || px.x() > frames[f].cols - 1 || px.y() > frames[f].rows - 1)
          continue;
        double nearest = kCapPx;
        for (const cv::Point2d& b : blobs[f]) nearest = std::min(nearest, std::hypot(b.x - px.x(), b.y - px.y()));
        sum += nearest;
        ++count;
      }
    }
    return count > 0 ? sum / count : kCapPx;
  };
  std::printf("ViSP cube/ (the die), %zu frames, 384x288; within: frames whose pips (faces seen within\n"
              "%.0f deg) lie within %.0f px (mean) of the frame's detected pip centroids, each pip to\n"
              "its nearest centroid, capped at %.0f px\n\n",
              n, kSeenDeg, kWithinPx, kCapPx);
  std::printf("%-36s %8s %10s %10s %12s %10s %10s\n", "tracker", "posed", "uncertain", "within", "within 0-39",
              "within 5px", "mean px");
  for (const Row& row : rows) {
    int posed = 0, uncertain = 0, within = 0, within_early = 0, within5 = 0;
    double sum = 0;
    for (size_t f = 0; f < n; ++f) {
      uncertain += row.uncertain[f];
      if (!row.posed[f]) continue;
      ++posed;
      const double e = pip_error(row.pose[f], f);
      sum += e;
      within += e <= kWithinPx;
      within_early += e <= kWithinPx && f < 40;
      within5 += e <= 5;
    }
    std::printf("%-36s %4d/%zu %10d %10d %12d %10d %10.2f\n", row.name.c_str(), posed, n, uncertain, within,
                within_early, within5, posed ? sum / posed : 0.0);
  }
  if (verbose)
    for (size_t f = 0; f < n; ++f) {
      std::printf("frame %2zu:", f);
      for (const Row& row : rows)
        std::printf("  %s %5.2f", row.posed[f] ? "posed" : (row.uncertain[f] ? "uncer" : "-----"),
                    row.posed[f] || row.uncertain[f] ? pip_error(row.pose[f], f) : 0.0);
      std::printf("\n");
    }
  return 0;
}
