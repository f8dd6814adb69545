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
//
// The generated mode: N sequences from tests/common/object_scenes.hpp, sequence i from seed
// S + i, each tracked by ours (outline edges, no corners) from the perturbed first pose and
// without one (the whole-frame search), and with --peer by ViSP's generic tracker (edges, KLT,
// both) from the same first pose; tallied per camera path, object and print (BENCHMARKS.md).
// --verbose: a line per sequence (rerun one alone with --seed S --count 1); --trace: a line per
// frame of ours; --dump DIR: every 5th frame as PNG, and with the true model edges drawn;
// --untimed: ours with search_budget_ms 0 (the whole-frame search bounded by its basis count:
// the same tallies on any machine and under any load, for comparing two builds).
// --library objects|dots|all: the edge objects (the default: the sequences as before the dot
// targets), the dot targets alone (a 4-dot and a 5-dot plate, a 3D constellation, the die as
// its pips: issue 22 item 4), or both (a seed's own stream picks a dot target in 4 of 9, and a
// seed that draws an edge object draws the same sequence as with `objects`). A dot target is
// tracked by the point path (a corner_object of bright_blobs, as dots_bench tracks it:
// tests/common/dot_scenes.hpp's dot_tracking), from the perturbed first pose and without one;
// it is in view when every dot it shows is (dots_bench's rule), right within 2 px of the mean
// image distance of those dots (modulo the die's symmetries); its search time is the match's
// (track() on the frame's blobs, the detector's time apart). ViSP's trackers (--peer) have no
// model of dots: they skip those sequences.
//
//   object_bench --seed S --count N [--frames F] [--peer] [--verbose] [--threads T] [--trace]
//                [--dump DIR] [--untimed] [--library objects|dots|all] [--edge-hypotheses N]
#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "artrack/detect/blobs.hpp"
#include "artrack/track/object_tracker.hpp"
#include "common/object_scenes.hpp"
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

// ---- The generated mode (tests/common/object_scenes.hpp) ----

namespace gen = artrack::testing;

// One tracker's frames on one sequence.
struct FrameResult {
  bool posed = false, tracked = false, searched = false;
  double error = kNaN, ms = 0;
  double search_ms = 0;  // the whole-frame search's own time (its budget's), where searched
};
struct SeqRun {
  std::vector<FrameResult> frames;
};

constexpr int kTrackers = 5;
const char* const kTrackerNames[kTrackers] = {
    "artrack outline, from the perturbed first pose", "artrack outline, no first pose (whole-frame search)",
    "ViSP vpMbGenericTracker edges, from the perturbed first pose",
    "ViSP vpMbGenericTracker KLT, from the perturbed first pose",
    "ViSP vpMbGenericTracker edges+KLT, from the perturbed first pose"};
const char* const kTrackerShort[kTrackers] = {"ours", "ours-noprior", "visp-edge", "visp-klt", "visp-hybrid"};

struct SeqResult {
  std::uint32_t seed = 0;
  bool dots = false;  // a dot target (tracked by its blobs; no peer)
  std::string object, print, light, path, distractor, background;
  std::vector<double> in_view;
  std::vector<bool> occluded;
  std::vector<SeqRun> runs;  // per tracker (the ViSP ones with --peer only)
  std::string error;
  double render_s = 0;
  double start_px = 0;  // the perturbed first pose's error
};

struct Tally {
  int seqs = 0, frames = 0, in_view = 0, right_tracked = 0, wrong_tracked = 0;
  int posed_in_view = 0;  // in-view frames posed (tracked or uncertain)
  int events = 0, never = 0, reacq_worst = 0;
  double reacq_sum = 0;
  double worst_ms = 0, worst_search_ms = 0;
  std::uint32_t worst_seed = 0, worst_search_seed = 0;
  int worst_frame = -1, worst_search_frame = -1;
  void add(const Tally& o) {
    seqs += o.seqs, frames += o.frames, in_view += o.in_view, right_tracked += o.right_tracked;
    posed_in_view += o.posed_in_view;
    wrong_tracked += o.wrong_tracked, events += o.events, never += o.never, reacq_sum += o.reacq_sum;
    reacq_worst = std::max(reacq_worst, o.reacq_worst);
    if (o.worst_ms > worst_ms) worst_ms = o.worst_ms, worst_seed = o.worst_seed, worst_frame = o.worst_frame;
    if (o.worst_search_ms > worst_search_ms)
      worst_search_ms = o.worst_search_ms, worst_search_seed = o.worst_search_seed,
      worst_search_frame = o.worst_search_frame;
  }
  std::string reacq() const {
    char b[64];
    if (events == 0)
      std::snprintf(b, sizeof b, "-/-");
    else
      std::snprintf(b, sizeof b, "%.1f/%d", reacq_sum / events, reacq_worst);
    return b;
  }
};

// In view: at least half the outline; back: 60 % and not occluded; gone: under 40 % or occluded.
// A dot target: in view and back when every dot it shows is in view (its in_view share is 1),
// gone otherwise (the point path poses a target from all of its dots, or a die's face from
// its pips: dots_bench's rule).
constexpr double kInView = 0.5, kBack = 0.6, kGone = 0.4;

Tally tally(const SeqResult& s, const SeqRun& run) {
  Tally t;
  t.seqs = 1;
  const double in_view_at = s.dots ? 1.0 : kInView, back_at = s.dots ? 1.0 : kBack,
               gone_below = s.dots ? 1.0 : kGone;
  bool pending = false;
  int start = -1;
  for (size_t f = 0; f < run.frames.size(); ++f) {
    const FrameResult& r = run.frames[f];
    const bool good = r.tracked && r.error <= kWithinPx;
    ++t.frames;
    if (s.in_view[f] >= in_view_at) {
      ++t.in_view;
      t.right_tracked += good;
      t.posed_in_view += r.posed;
    }
    t.wrong_tracked += r.tracked && r.error > kWrongPx;
    if (r.ms > t.worst_ms) t.worst_ms = r.ms, t.worst_seed = s.seed, t.worst_frame = static_cast<int>(f);
    if (r.searched && r.search_ms > t.worst_search_ms)
      t.worst_search_ms = r.search_ms, t.worst_search_seed = s.seed, t.worst_search_frame = static_cast<int>(f);
    // Re-acquisition: after a frame with the object gone or not tracked, from the first frame
    // it is back in view, the frames until it is tracked and right again.
    const bool gone = s.in_view[f] < gone_below || s.occluded[f];
    const bool back = s.in_view[f] >= back_at && !s.occluded[f];
    if (pending) {
      if (gone)
        start = -1;
      else if (start < 0 && back)
        start = static_cast<int>(f);
      if (start >= 0 && good) {
        const int n = static_cast<int>(f) - start;
        ++t.events;
        t.reacq_sum += n;
        t.reacq_worst = std::max(t.reacq_worst, n);
        pending = false;
        start = -1;
        continue;
      }
    }
    if (!pending && (gone || !r.tracked)) pending = true, start = -1;
  }
  if (pending && start >= 0) ++t.never;  // back in view, never right again by the end
  return t;
}

bool g_trace = false;  // --trace: a line a frame
bool g_untimed = false;  // --untimed: the search bounded by its basis count, not the clock
bool g_texture = true;   // --no-texture: edges alone (TrackingOptions::texture off)
bool g_texture_vouches = false;  // --texture-vouches: TrackingOptions::texture_vouches on
bool g_relocalize = true;  // --no-relocalize: no keyframe relocalization (TrackingOptions::relocalize off)
// --edge-hypotheses N (TrackingOptions::edge_hypotheses; its default 1: the best-supported line)
int g_edge_hypotheses = artrack::track::TrackingOptions{}.edge_hypotheses;

SeqRun run_ours_generated(const gen::GeneratedSequence& s, bool prior) {
  artrack::track::TrackingOptions tracking;
  tracking.use_points = false;
  tracking.edges = artrack::track::TrackingOptions::Edges::outline;
  tracking.acquire = true;
  if (g_untimed) tracking.search_budget_ms = 0;
  tracking.texture = g_texture;
  tracking.texture_vouches = g_texture_vouches;
  tracking.relocalize = g_relocalize;
  tracking.edge_hypotheses = g_edge_hypotheses;
  if (prior) tracking.initial_cam_from_target = gen::perturbed_first_pose(s);
  artrack::track::ObjectTracker tracker(s.model, tracking, s.camera);
  tracker.prepare(s.size);
  artrack::track::TargetState state = tracker.initial_state();
  SeqRun run;
  if (g_trace && prior) {
    std::printf("trace seed %u model %s:", s.seed, s.model.name.c_str());
    for (const Vec3& p : s.model.points) std::printf(" (%.4f %.4f %.4f)", p.x(), p.y(), p.z());
    std::printf("\n  faces:");
    for (const auto& face : s.model.faces) {
      std::printf(" [");
      for (int i : face) std::printf(" %d", i);
      std::printf(" ]");
    }
    std::printf("\n");
  }
  for (size_t f = 0; f < s.gray.size(); ++f) {
    const auto t0 = Clock::now();
    const artrack::track::ObjectTrack t = tracker.track(state, {}, &s.gray[f]);
    FrameResult r;
    r.ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    r.posed = t.status == artrack::track::TargetStatus::ok;
    r.tracked = r.posed && !t.uncertain;
    r.searched = t.searched;
    r.search_ms = t.search_ms;
    if (r.posed) r.error = gen::visible_corner_error_px(s, static_cast<int>(f), t.cam_from_target, !prior);
    if (g_trace)
      std::printf("trace seed %u %s frame %zu: in_view %.2f%s status %d uncertain %d searched %d found %d "
                  "error %.2f px, %.1f ms (search %.1f ms, detect %.1f ms; edges %d, coverage %.2f, rms %.2f, "
                  "conf %.2f, klt %d/%d%s method %d%s)\n",
                  s.seed, prior ? "prior" : "noprior", f, s.in_view[f], s.occluded[f] ? " occluded" : "",
                  static_cast<int>(t.status), t.uncertain, t.searched, t.found_by_search, r.error, r.ms, t.search_ms, t.detect_ms,
                  t.points, t.coverage, t.rms_px, t.confidence, t.texture_inliers, t.texture_followed,
                  t.vouched_by_texture ? " vouched" : "", static_cast<int>(t.method),
                  t.relocalized ? " relocalized" : "");
    run.frames.push_back(r);
  }
  return run;
}

// A dot target: the point path on the frame's bright blobs (dot_scenes' dot_tracking, as
// dots_bench runs it), from the perturbed first pose or without one.
SeqRun run_dots_generated(const gen::GeneratedSequence& s, bool prior) {
  gen::DotTracking dt = gen::dot_tracking(s.dot, g_untimed ? 0 : 30);
  if (prior) dt.options.initial_cam_from_target = gen::perturbed_first_pose(s);
  artrack::track::ObjectTracker tracker(dt.model, dt.options, s.camera);
  artrack::track::TargetState state;
  SeqRun run;
  for (size_t f = 0; f < s.gray.size(); ++f) {
    const std::vector<cv::Point2d> blobs = artrack::detect::detect_blobs(s.gray[f]);
    const auto t0 = Clock::now();
    const artrack::track::ObjectTrack t = tracker.track(state, blobs, nullptr);
    FrameResult r;
    r.ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    r.posed = t.status == artrack::track::TargetStatus::ok;
    r.tracked = r.posed && !t.uncertain;
    r.searched = t.searched;
    r.search_ms = r.ms;  // the match's time where the whole frame was searched (dots_bench's)
    if (r.posed) r.error = gen::dot_error_px(s.dot, s.camera, s.scored[f], s.truth[f], t.cam_from_target);
    if (g_trace)
      std::printf("trace seed %u %s %s frame %zu: in_view %.2f%s status %d uncertain %d searched %d error "
                  "%.2f px, rms %.2f px, %zu blobs, %.1f ms\n",
                  s.seed, s.object.c_str(), prior ? "prior" : "noprior", f, s.in_view[f],
                  s.occluded[f] ? " occluded" : "", static_cast<int>(t.status), t.uncertain, t.searched,
                  r.error, t.rms_px, blobs.size(), r.ms);
    run.frames.push_back(r);
  }
  return run;
}

SeqRun run_peer_generated(const gen::GeneratedSequence& s, int which, const std::filesystem::path& dir,
                          std::string* error) {
  artrack::bench::GenericSetup setup;
  setup.cao_file = (dir / ("seed" + std::to_string(s.seed) + ".cao")).string();
  std::ofstream(setup.cao_file) << artrack::testing::to_cao(s.model);
  setup.fx = s.camera.fx;
  setup.fy = s.camera.fy;
  setup.cx = s.camera.cx;
  setup.cy = s.camera.cy;
  setup.track_first_frame = true;  // frame 0 tracked from the first pose, as ours is
  const Pose first = gen::perturbed_first_pose(s);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) setup.initial[static_cast<size_t>(4 * i + j)] = first.rotation(i, j);
    setup.initial[static_cast<size_t>(4 * i + 3)] = first.translation(i);
  }
  const artrack::bench::GenericRun visp =
      which == 2   ? artrack::bench::run_visp_generic_edge_tracker(setup, s.gray)
      : which == 3 ? artrack::bench::run_visp_generic_klt_tracker(setup, s.gray)
                   : artrack::bench::run_visp_generic_hybrid_tracker(setup, s.gray);
  std::filesystem::remove(setup.cao_file);
  SeqRun run;
  if (!visp.error.empty()) {
    *error = visp.error;
    return run;
  }
  for (size_t f = 0; f < visp.poses.size(); ++f) {
    const auto& m = visp.poses[f];
    artrack::Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r(i, j) = m[static_cast<size_t>(4 * i + j)];
    FrameResult fr;
    fr.posed = fr.tracked = !visp.failed[f];  // ViSP has no uncertain state
    fr.ms = visp.frame_ms[f];
    if (fr.posed) fr.error = gen::visible_corner_error_px(s, static_cast<int>(f), Pose(r, Vec3(m[3], m[7], m[11])));
    if (g_trace)
      std::printf("trace seed %u %s frame %zu: in_view %.2f%s failed %d error %.2f px, %.1f ms\n", s.seed,
                  kTrackerShort[which], f, s.in_view[f], s.occluded[f] ? " occluded" : "",
                  static_cast<int>(visp.failed[f]), fr.error, fr.ms);
    run.frames.push_back(fr);
  }
  return run;
}

void print_summary(const Tally& t) {
  std::printf("  overall: in-view %d, right+tracked %d (%.1f %%), wrong+tracked %d, reacquire %s "
              "(mean/worst frames, %d events, %d never), worst %.1f ms (seed %u frame %d)",
              t.in_view, t.right_tracked, t.in_view ? 100.0 * t.right_tracked / t.in_view : 0.0,
              t.wrong_tracked, t.reacq().c_str(), t.events, t.never, t.worst_ms, t.worst_seed, t.worst_frame);
  if (t.worst_search_frame >= 0)
    std::printf(", worst search %.1f ms (seed %u frame %d)", t.worst_search_ms, t.worst_search_seed,
                t.worst_search_frame);
  std::printf("\n");
}

// posed: in-view frames posed (tracked or uncertain); search ms: the worst whole-frame search.
void print_table(const char* what, const std::map<std::string, Tally>& rows) {
  std::printf("  %-13s %4s %7s %6s %9s %6s %9s %7s %5s %8s %9s\n", what, "seqs", "in-view", "posed",
              "right+trk", "%", "wrong+trk", "reacq", "never", "worst ms", "search ms");
  for (const auto& [name, t] : rows)
    std::printf("  %-13s %4d %7d %6d %9d %6.1f %9d %7s %5d %8.1f %9.1f\n", name.c_str(), t.seqs, t.in_view,
                t.posed_in_view, t.right_tracked, t.in_view ? 100.0 * t.right_tracked / t.in_view : 0.0,
                t.wrong_tracked, t.reacq().c_str(), t.never, t.worst_ms, t.worst_search_ms);
}

// Long (about 155 lines): the run (threads, the peers' silencing) and its report in one
// place, so that what is printed is visibly what was run.
int generated_mode(std::uint32_t seed, int count, int frames, bool peer, bool verbose, int threads,
                   const std::string& dump, gen::Library library) {
  const std::string status = gen::background_photos_status();
  if (!status.empty()) {
    std::fprintf(stderr, "object_bench: %s\n", status.c_str());
    return 2;
  }
  const auto wall0 = Clock::now();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("artrack_object_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::vector<SeqResult> results(static_cast<size_t>(count));
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int i = next++; i < count; i = next++) {
      SeqResult& r = results[static_cast<size_t>(i)];
      const auto t0 = Clock::now();
      const gen::GeneratedSequence s =
          gen::generate_sequence(seed + static_cast<std::uint32_t>(i), frames, true, library);
      r.render_s = std::chrono::duration<double>(Clock::now() - t0).count();
      r.seed = s.seed;
      r.object = s.object, r.print = s.print, r.light = s.light, r.path = s.path;
      r.distractor = s.distractor, r.background = s.background;
      r.in_view = s.in_view;
      r.occluded = s.occluded;
      r.dots = s.dots;
      if (!s.truth.empty())
        r.start_px = s.dots ? gen::dot_error_px(s.dot, s.camera, s.scored[0], s.truth[0], gen::perturbed_first_pose(s))
                            : gen::visible_corner_error_px(s, 0, gen::perturbed_first_pose(s));
      if (s.gray.empty()) {
        r.error = "no OSMesa context";
        continue;
      }
      if (!dump.empty())  // every 5th frame, the true model edges drawn over it (red: outline)
        for (size_t f = 0; f < s.gray.size(); f += 5) {
          cv::Mat c;
          cv::cvtColor(s.gray[f], c, cv::COLOR_GRAY2BGR);
          const auto& m = s.model;
          for (const auto& face : m.faces)
            for (size_t k = 0; k < face.size(); ++k) {
              const Vec3 a = s.truth[f] * m.points[static_cast<size_t>(face[k])];
              const Vec3 b = s.truth[f] * m.points[static_cast<size_t>(face[(k + 1) % face.size()])];
              if (a.z() < 0.01 || b.z() < 0.01) continue;
              const artrack::Vec2 pa = s.camera.project(a), pb = s.camera.project(b);
              cv::line(c, cv::Point2d(pa.x(), pa.y()), cv::Point2d(pb.x(), pb.y()), cv::Scalar(0, 0, 255), 1,
                       cv::LINE_AA);
            }
          char label[128];
          std::snprintf(label, sizeof label, "%s %s %s %s in_view %.2f", s.object.c_str(), s.print.c_str(),
                        s.path.c_str(), s.distractor.c_str(), s.in_view[f]);
          cv::putText(c, label, {5, 15}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 255, 255), 1);
          const std::string base = dump + "/seed" + std::to_string(s.seed) + "_f" + std::to_string(f);
          cv::imwrite(base + ".png", s.gray[f]);
          cv::imwrite(base + "_truth.png", c);
        }
      if (s.dots) {
        r.runs.push_back(run_dots_generated(s, true));
        r.runs.push_back(run_dots_generated(s, false));
        continue;  // no peer has a model of dots
      }
      r.runs.push_back(run_ours_generated(s, true));
      r.runs.push_back(run_ours_generated(s, false));
      if (peer)
        for (int k = 2; k < kTrackers && r.error.empty(); ++k) r.runs.push_back(run_peer_generated(s, k, dir, &r.error));
    }
  };
  // ViSP writes its complaints ("Not enough key points to track", "Degenerate case") on stdout
  // and stderr, from every thread: both go to /dev/null while the peers run (run_generic's own
  // silencing of loadModel then saves and restores /dev/null, whatever the threads' order).
  const bool silence = peer && !g_trace;
  int saved_out = -1, saved_err = -1;
  if (silence) {
    std::fflush(stdout);
    std::fflush(stderr);
    saved_out = dup(1);
    saved_err = dup(2);
    const int null = open("/dev/null", O_WRONLY);
    if (null >= 0) {
      dup2(null, 1);
      dup2(null, 2);
      close(null);
    }
  }
  std::vector<std::thread> pool;
  for (int k = 0; k < std::max(1, threads); ++k) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  if (silence) {
    std::fflush(stdout);
    std::fflush(stderr);
    if (saved_out >= 0) dup2(saved_out, 1), close(saved_out);
    if (saved_err >= 0) dup2(saved_err, 2), close(saved_err);
  }
  std::filesystem::remove_all(dir);
  for (const SeqResult& r : results)
    if (!r.error.empty()) {
      std::fprintf(stderr, "object_bench: seed %u: %s\n", r.seed, r.error.c_str());
      return 2;
    }
  const int trackers = peer ? kTrackers : 2;
  std::printf("Generated sequences (tests/common/object_scenes.hpp): seeds %u-%u, %d frames 640x480 each;\n"
              "in view: at least %.0f %% of the model's outline inside the image (not behind the panel or distractor);\n"
              "tracked: posed and not uncertain; right: within %.0f px (mean distance of the visible projected\n"
              "vertices to the truth's; no first pose: to the nearest, up to symmetry); wrong: more than %.0f px;\n"
              "reacquire: frames from the object's return (%.0f %% in view, not occluded) after a frame with it\n"
              "under %.0f %% or occluded or not tracked, until tracked and right (never: not by the end)\n",
              seed, seed + static_cast<std::uint32_t>(count) - 1, frames, 100 * kInView, kWithinPx, kWrongPx,
              100 * kBack, 100 * kGone);
  if (library != gen::Library::objects)
    std::printf("dot targets (plate4, plate5, constellation, dot_die): in view, and back, when every dot they show\n"
                "is (inside the image, resolved, not behind the panel); right: the mean image distance of those\n"
                "dots within %.0f px (the die modulo its symmetries); search ms: the match's (track() on the blobs)\n",
                kWithinPx);
  if (verbose) {
    std::printf("\nseed  object   print     light  path       distractor start | per tracker: in-view "
                "right+trk wrong+trk reacq never worst-ms  [background]\n");
    for (const SeqResult& r : results) {
      std::printf("%-5u %-8s %-9s %-6s %-10s %-10s %5.1f", r.seed, r.object.c_str(), r.print.c_str(),
                  r.light.c_str(), r.path.c_str(), r.distractor.c_str(), r.start_px);
      for (int k = 0; k < trackers && k < static_cast<int>(r.runs.size()); ++k) {
        const Tally t = tally(r, r.runs[static_cast<size_t>(k)]);
        std::printf(" | %s %d %d %d %s %d %.0f", kTrackerShort[k], t.in_view, t.right_tracked, t.wrong_tracked,
                    t.reacq().c_str(), t.never, t.worst_ms);
      }
      std::printf("  [%s]\n", r.background.c_str());
    }
  }
  for (int k = 0; k < trackers; ++k) {
    Tally all;
    std::map<std::string, Tally> by_path, by_object, by_print, by_kind;
    for (const SeqResult& r : results) {
      if (k >= static_cast<int>(r.runs.size())) continue;  // a dot target: no peer
      const Tally t = tally(r, r.runs[static_cast<size_t>(k)]);
      all.add(t);
      by_path[r.path].add(t);
      by_object[r.object].add(t);
      by_print[r.print].add(t);
      by_kind[r.dots ? "dot targets" : "edge objects"].add(t);
    }
    if (all.seqs == 0) continue;
    std::printf("\n%s%s\n", kTrackerNames[k],
                k < 2 && library != gen::Library::objects
                    ? " (dot targets: bright blobs, the point path; edge objects: outline)"
                    : "");
    print_summary(all);
    if (library == gen::Library::all) print_table("kind", by_kind);
    print_table("path", by_path);
    print_table("object", by_object);
    print_table("print", by_print);
  }
  double render_s = 0;
  for (const SeqResult& r : results) render_s += r.render_s;
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double cpu_s = static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                       1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  std::printf("\n%d sequences on %d threads: %.1f s wall, %.1f s CPU (rendering %.1f s of thread time)\n",
              count, std::max(1, threads), std::chrono::duration<double>(Clock::now() - wall0).count(), cpu_s,
              render_s);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 3;
  std::string only;
  bool generated = false, peer = false, verbose = false;
  long seed = 0;
  int count = 1, frames = 30, threads = 2;
  std::string dump;
  artrack::testing::Library library = artrack::testing::Library::objects;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) {
      only = argv[++i];
    } else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
      generated = true;
      seed = std::atol(argv[++i]);
    } else if (!std::strcmp(argv[i], "--count") && i + 1 < argc) {
      count = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) {
      frames = std::max(2, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) {
      threads = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--dump") && i + 1 < argc) {
      dump = argv[++i];
    } else if (!std::strcmp(argv[i], "--untimed")) {
      g_untimed = true;
    } else if (!std::strcmp(argv[i], "--library") && i + 1 < argc &&
               (!std::strcmp(argv[i + 1], "objects") || !std::strcmp(argv[i + 1], "dots") ||
                !std::strcmp(argv[i + 1], "all"))) {
      const std::string l = argv[++i];
      library = l == "dots"  ? artrack::testing::Library::dots
                : l == "all" ? artrack::testing::Library::all
                             : artrack::testing::Library::objects;
    } else if (!std::strcmp(argv[i], "--no-texture")) {
      g_texture = false;
    } else if (!std::strcmp(argv[i], "--texture-vouches")) {
      g_texture_vouches = true;
    } else if (!std::strcmp(argv[i], "--no-relocalize")) {
      g_relocalize = false;
    } else if (!std::strcmp(argv[i], "--edge-hypotheses") && i + 1 < argc) {
      g_edge_hypotheses = std::clamp(std::atoi(argv[++i]), 1, 8);
    } else if (!std::strcmp(argv[i], "--peer")) {
      peer = true;
    } else if (!std::strcmp(argv[i], "--trace")) {
      g_trace = true;
    } else if (!std::strcmp(argv[i], "--verbose")) {
      verbose = true;
    } else {
      std::fprintf(stderr,
                   "usage: object_bench [--repeats N] [--scene NAME]\n"
                   "       object_bench --seed S --count N [--frames F] [--peer] [--verbose] [--threads T]"
                   " [--trace] [--dump DIR] [--untimed] [--no-texture] [--texture-vouches] [--no-relocalize]\n"
                   "                    [--library objects|dots|all] [--edge-hypotheses N]\n");
      return 2;
    }
  }
  if (generated)
    return generated_mode(static_cast<std::uint32_t>(seed), count, frames, peer, verbose, threads, dump, library);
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
