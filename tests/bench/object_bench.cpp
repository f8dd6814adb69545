// The corner_object tracker against ViSP's vpMbGenericTracker (moving edges) on the rendered
// sequences with known poses (tests/common/rendered_objects.hpp: a cube orbited, panned out of
// the image and back, occluded and moved, standing on a plate whose edges run beside its own;
// an L-shaped block), both from the same perturbed first pose, in the same run.
//
// Per tracker and sequence: frames posed; of those, reported tracked (ours: not "uncertain";
// ViSP has no such state: every pose it gives is its answer); within 2 px (the mean distance of
// the model's projected corners to the truth's, over the corners in the image); the mean of that distance over the posed
// frames; wrong frames reported as tracked (more than 5 px off); ms per frame (track() only,
// best of the repeats) and the worst frame's (ours: where the whole frame is searched). "outline, no prior" starts without a pose (the whole-frame search); its
// error is to the nearest true corner (a cube is found up to its symmetry).
//
//   object_bench [--repeats N] [--scene NAME]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "artrack/track/object_tracker.hpp"
#include "common/rendered_objects.hpp"
#include "visp_peer.hpp"

namespace {

using artrack::Pose;
using artrack::Vec3;
using Clock = std::chrono::steady_clock;
constexpr double kWithinPx = 2.0, kWrongPx = 5.0;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Row {
  std::vector<bool> posed, tracked;
  std::vector<Pose> pose;
  double ms_per_frame = 0, worst_ms = 0;  // mean and worst track() time per frame
  bool up_to_symmetry = false;
};

void report(const char* name, const artrack::testing::RenderedSequence& s, const Row& r) {
  int posed = 0, tracked = 0, within = 0, wrong_tracked = 0;
  double sum = 0;
  for (size_t f = 0; f < s.truth.size(); ++f) {
    if (!r.posed[f]) continue;
    ++posed;
    tracked += r.tracked[f];
    const double e =
        artrack::testing::corner_error_px(s, static_cast<int>(f), r.pose[f], r.up_to_symmetry);
    sum += e;
    within += e <= kWithinPx;
    wrong_tracked += r.tracked[f] && e > kWrongPx;
  }
  std::printf("%-10s %-26s %3d/%zu %8d %8d %10.2f %8d %9.3f %9.1f\n", s.name.c_str(), name, posed,
              s.truth.size(), tracked, within, posed ? sum / posed : 0.0, wrong_tracked,
              r.ms_per_frame, r.worst_ms);
}

Row run_ours(const artrack::testing::RenderedSequence& s, bool points,
             artrack::track::TrackingOptions::Edges edges, bool prior, int repeats) {
  artrack::track::TrackingOptions tracking;
  tracking.use_points = points;
  tracking.edges = edges;
  if (prior) tracking.initial_cam_from_target = artrack::testing::perturbed_first_pose(s);
  Row best;
  for (int rep = 0; rep < repeats; ++rep) {
    artrack::track::ObjectTracker tracker(s.model, tracking, s.camera);
    artrack::track::TargetState state = tracker.initial_state();
    Row row;
    row.up_to_symmetry = !prior;
    double ms = 0;
    for (const cv::Mat& gray : s.gray) {
      const auto t0 = Clock::now();
      const artrack::track::ObjectTrack t = tracker.track(state, {}, &gray);
      const double frame_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      ms += frame_ms;
      row.worst_ms = std::max(row.worst_ms, frame_ms);
      const bool ok = t.status == artrack::track::TargetStatus::ok;
      row.posed.push_back(ok);
      row.tracked.push_back(ok && !t.uncertain);
      row.pose.push_back(t.cam_from_target);
    }
    row.ms_per_frame = ms / static_cast<double>(s.gray.size());
    if (rep == 0 || row.ms_per_frame < best.ms_per_frame) best = std::move(row);
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 3;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) {
      only = argv[++i];
    } else {
      std::fprintf(stderr, "usage: object_bench [--repeats N] [--scene NAME]\n");
      return 2;
    }
  }
  using artrack::testing::Scene;
  using E = artrack::track::TrackingOptions::Edges;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("artrack_object_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::printf("Rendered sequences (tests/common/rendered_objects.hpp), 60 frames 640x480 each;\n"
              "error: mean distance of the model's projected corners to the truth's (px);\n"
              "tracked: posed and reported tracked; wrong: tracked and more than %.0f px off\n\n",
              kWrongPx);
  std::printf("%-10s %-26s %7s %8s %8s %10s %8s %9s %9s\n", "sequence", "tracker", "posed",
              "tracked", "<=2px", "mean px", "wrong", "ms/frame", "worst ms");
  int ran = 0;
  for (Scene scene : {Scene::orbit, Scene::pan_out, Scene::occluded, Scene::on_plate,
                      Scene::l_block, Scene::beam, Scene::edge_on}) {
    if (!only.empty() && only != artrack::testing::scene_name(scene)) continue;
    const artrack::testing::RenderedSequence s = artrack::testing::render_sequence(scene);
    if (s.gray.empty()) {
      std::fprintf(stderr, "object_bench: no OSMesa context\n");
      return 2;
    }
    ++ran;
    report("artrack outline", s, run_ours(s, false, E::outline, true, repeats));
    report("artrack all edges", s, run_ours(s, false, E::all, true, repeats));
    report("artrack corners+outline", s, run_ours(s, true, E::outline, true, repeats));
    report("artrack outline, no prior", s, run_ours(s, false, E::outline, false, repeats));
    // The peer, from the same first pose.
    artrack::bench::GenericSetup setup;
    setup.cao_file = (dir / (s.name + ".cao")).string();
    std::ofstream(setup.cao_file) << artrack::testing::to_cao(s.model);
    setup.fx = s.camera.fx;
    setup.fy = s.camera.fy;
    setup.cx = s.camera.cx;
    setup.cy = s.camera.cy;
    const Pose first = artrack::testing::perturbed_first_pose(s);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) setup.initial[static_cast<size_t>(4 * i + j)] = first.rotation(i, j);
      setup.initial[static_cast<size_t>(4 * i + 3)] = first.translation(i);
    }
    artrack::bench::GenericRun visp = artrack::bench::run_visp_generic_edge_tracker(setup, s.gray);
    for (int rep = 1; rep < repeats && visp.error.empty(); ++rep)
      visp.ms_per_frame = std::min(
          visp.ms_per_frame, artrack::bench::run_visp_generic_edge_tracker(setup, s.gray).ms_per_frame);
    if (!visp.error.empty()) {
      std::fprintf(stderr, "object_bench: %s\n", visp.error.c_str());
      return 2;
    }
    Row peer;
    peer.ms_per_frame = visp.ms_per_frame;
    peer.worst_ms = kNaN;
    for (size_t f = 0; f < visp.poses.size(); ++f) {
      const auto& m = visp.poses[f];
      artrack::Mat3 r;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) r(i, j) = m[static_cast<size_t>(4 * i + j)];
      peer.pose.emplace_back(r, Vec3(m[3], m[7], m[11]));
      peer.posed.push_back(!visp.failed[f]);
      peer.tracked.push_back(!visp.failed[f]);
    }
    report("ViSP vpMbGenericTracker", s, peer);
  }
  std::filesystem::remove_all(dir);
  if (ran == 0) {
    std::fprintf(stderr, "object_bench: no sequence named %s\n", only.c_str());
    return 2;
  }
  return 0;
}
