// ViSP's mire-2 recording (Debian visp-images-data, GPL-2, read in place: 501 frames, 384x288,
// a black plate with four white dots at a rectangle's corners and a larger one near its
// centre): artrack's corner_object tracker on its five bright blobs (data/visp_mire2/scene.json,
// the layout and camera fitted to the images by scripts/derive_mire2.py) beside the peer, ViSP's
// own vpDot2 tracking of the five dots with vpPose on every frame, on the same frames in the
// same run.
//
// The peer starts each vpDot2 at its dot's centroid in the first frame, found here by a simple
// rule (threshold, connected components, a roughly elliptical spot on a dark surround; the
// largest is the centre dot, the four nearest it the corners, ordered by angle around it as
// the derivation orders the scene's points). There is no ground truth: artrack's poses are
// compared with ViSP's (rotation difference; the model points' projections), and both are scored
// by their frame-to-frame smoothness (the rotation's second difference). Translations are known
// only up to the layout's scale (the long side set to 0.1 m).
//
//   mire2_bench [--frames DIR] [--count N] [--repeats N] [--csv FILE] [--centroids FILE]
//
// --centroids: the derivation's per-frame centroids (scripts/derive_mire2.py writes
// build/mire2_centroids.csv), set against the peer's vpDot2 centroids frame by frame.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "artrack/core/metrics.hpp"
#include "artrack/detect/blobs.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/track/object_tracker.hpp"
#include "artrack/track/tracking.hpp"
#include "pipeline/scene.hpp"
#include "visp_dots_peer.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using artrack::Pose;
using artrack::Vec2;
using artrack::Vec3;
const std::string kData = ARTRACK_DATA_DIR;
constexpr double kDeg = 180.0 / M_PI;
constexpr int kSkip = 77;  // ctest's SKIP_RETURN_CODE: the recording is not installed

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct Track {
  std::string name;
  std::vector<bool> ok;
  std::vector<Pose> pose;
  double ms_per_frame = 0;
  int uncertain = 0;
};

// The five dots in the first frame: white spots (above 200 of 255; the dots saturate, the
// plate's sheen reaches 150) about as full as an ellipse fills its bounding box, whose
// surround (a ring a third of the spot wide) is mostly dark; the largest is the centre dot, the
// four spots nearest it are the corners, ordered top-left, top-right, bottom-right, bottom-left
// (by angle around the centre dot from -135 degrees, image y down), then the centre dot.
std::vector<std::array<double, 2>> first_frame_dots(const cv::Mat& gray) {
  cv::Mat mask, labels, stats, centroids;
  cv::threshold(gray, mask, 200, 255, cv::THRESH_BINARY);
  const int count = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  struct Spot {
    double x, y, area;
  };
  std::vector<Spot> spots;
  for (int c = 1; c < count; ++c) {
    const int x = stats.at<int>(c, cv::CC_STAT_LEFT), y = stats.at<int>(c, cv::CC_STAT_TOP);
    const int w = stats.at<int>(c, cv::CC_STAT_WIDTH), h = stats.at<int>(c, cv::CC_STAT_HEIGHT);
    const int area = stats.at<int>(c, cv::CC_STAT_AREA);
    if (area < 12 || area > 6000 || x == 0 || y == 0 || x + w >= gray.cols || y + h >= gray.rows)
      continue;
    const double fill = area / static_cast<double>(w * h);  // pi/4 for an upright ellipse
    if (fill < 0.55 || fill > 0.95 || std::min(w, h) < 0.25 * std::max(w, h)) continue;
    const int pad = std::max(3, static_cast<int>(0.35 * std::max(w, h)));
    const cv::Rect outer = cv::Rect(x - pad, y - pad, w + 2 * pad, h + 2 * pad) &
                           cv::Rect(0, 0, gray.cols, gray.rows);
    const cv::Rect inner(x - 2, y - 2, w + 4, h + 4);
    std::vector<uint8_t> ring;
    for (int v = outer.y; v < outer.y + outer.height; ++v)
      for (int u = outer.x; u < outer.x + outer.width; ++u)
        if (!inner.contains({u, v})) ring.push_back(gray.at<uint8_t>(v, u));
    if (ring.empty()) continue;
    std::nth_element(ring.begin(), ring.begin() + ring.size() / 2, ring.end());
    if (ring[ring.size() / 2] > 160) continue;
    spots.push_back({centroids.at<double>(c, 0), centroids.at<double>(c, 1),
                     static_cast<double>(area)});
  }
  if (spots.size() < 5) return {};
  std::sort(spots.begin(), spots.end(),
            [](const Spot& a, const Spot& b) { return a.area > b.area; });
  const Spot centre = spots[0];
  auto distance = [&](const Spot& s) { return std::hypot(s.x - centre.x, s.y - centre.y); };
  std::sort(spots.begin() + 1, spots.end(),
            [&](const Spot& a, const Spot& b) { return distance(a) < distance(b); });
  std::vector<Spot> corners(spots.begin() + 1, spots.begin() + 5);
  auto turn = [&](const Spot& s) {
    return std::fmod(std::atan2(s.y - centre.y, s.x - centre.x) + 3 * M_PI / 4 + 2 * M_PI,
                     2 * M_PI);
  };
  std::sort(corners.begin(), corners.end(),
            [&](const Spot& a, const Spot& b) { return turn(a) < turn(b); });
  std::vector<std::array<double, 2>> out;
  for (const Spot& s : corners) out.push_back({s.x, s.y});
  out.push_back({centre.x, centre.y});
  return out;
}

// The derivation's centroids: frame, then x, y of each dot in the scene's order.
std::vector<std::vector<double>> read_centroids(const std::string& path) {
  std::vector<std::vector<double>> rows;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) row.push_back(std::atof(cell.c_str()));
    if (row.size() >= 11) rows.push_back(std::vector<double>(row.begin() + 1, row.end()));
  }
  return rows;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(p / 100 * v.size())) - 1);
  return v[k];
}

// Second difference of the rotation over consecutive posed frames (degrees), as the pipeline's
// timing report measures jitter: the angle between one frame-to-frame rotation and the next.
struct Jitter {
  double mean = NAN, rms = NAN;
  int triples = 0;
};
Jitter rotation_jitter(const Track& t) {
  Jitter j;
  double sum = 0, sq = 0;
  for (size_t f = 2; f < t.ok.size(); ++f) {
    if (!t.ok[f] || !t.ok[f - 1] || !t.ok[f - 2]) continue;
    const artrack::Mat3 rb = t.pose[f - 1].rotation * t.pose[f - 2].rotation.transpose();
    const artrack::Mat3 rc = t.pose[f].rotation * t.pose[f - 1].rotation.transpose();
    const double d = artrack::rotation_error_rad(rb, rc) * kDeg;
    sum += d;
    sq += d * d;
    ++j.triples;
  }
  if (j.triples > 0) {
    j.mean = sum / j.triples;
    j.rms = std::sqrt(sq / j.triples);
  }
  return j;
}

void usage() {
  std::fprintf(stderr,
               "usage: mire2_bench [--frames DIR] [--count N] [--repeats N] [--csv FILE] "
               "[--centroids FILE]\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = "/usr/share/visp-images-data/ViSP-images/mire-2";
  std::string csv, centroids_file;
  int repeats = 3;
  size_t count = 0;  // 0: every frame
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) {
      dir = argv[++i];
    } else if (!std::strcmp(argv[i], "--count") && i + 1 < argc) {
      count = static_cast<size_t>(std::max(1, std::atoi(argv[++i])));
    } else if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--csv") && i + 1 < argc) {
      csv = argv[++i];
    } else if (!std::strcmp(argv[i], "--centroids") && i + 1 < argc) {
      centroids_file = argv[++i];
    } else {
      usage();
      return 2;
    }
  }
  std::vector<cv::Mat> frames;
  for (int f = 1; count == 0 || frames.size() < count; ++f) {
    char name[64];
    std::snprintf(name, sizeof name, "/image.%04d.pgm", f);
    if (!std::filesystem::exists(dir + name)) break;
    cv::Mat gray = cv::imread(dir + name, cv::IMREAD_GRAYSCALE);
    if (gray.empty()) break;
    frames.push_back(gray);
  }
  if (frames.empty()) {
    std::fprintf(stderr, "mire2_bench: no frames %s/image.NNNN.pgm (Debian visp-images-data)\n",
                 dir.c_str());
    return kSkip;
  }
  std::string error;
  const auto scene = artrack::app::load_scene(kData + "/visp_mire2/scene.json", &error);
  const auto calib = artrack::detect::load_calibration(kData + "/visp_mire2/calib.yml", &error);
  if (!scene || !calib) {
    std::fprintf(stderr, "mire2_bench: %s\n", error.c_str());
    return 2;
  }
  const artrack::detect::TargetModel& mire = scene->targets.at(0).model;
  const artrack::Camera& camera = calib->camera;
  const size_t n = frames.size();

  // The peer, from the first frame's dots.
  artrack::bench::DotsSetup setup;
  for (const Vec3& p : mire.points) setup.model.push_back({p.x(), p.y(), p.z()});
  setup.first_px = first_frame_dots(frames[0]);
  if (setup.first_px.size() != mire.points.size()) {
    std::fprintf(stderr, "mire2_bench: the first frame's five dots were not found\n");
    return 2;
  }
  setup.fx = camera.fx;
  setup.fy = camera.fy;
  setup.cx = camera.cx;
  setup.cy = camera.cy;
  artrack::bench::DotsRun visp = artrack::bench::run_visp_dots(setup, frames);
  for (int rep = 1; rep < repeats && visp.error.empty(); ++rep) {  // the best time of the repeats
    const artrack::bench::DotsRun again = artrack::bench::run_visp_dots(setup, frames);
    visp.track_ms_per_frame = std::min(visp.track_ms_per_frame, again.track_ms_per_frame);
    visp.pose_ms_per_frame = std::min(visp.pose_ms_per_frame, again.pose_ms_per_frame);
  }
  if (!visp.error.empty()) {
    std::fprintf(stderr, "mire2_bench: %s\n", visp.error.c_str());
    return 2;
  }
  Track peer;
  peer.name = "ViSP vpDot2 + vpPose (peer)";
  peer.ms_per_frame = visp.track_ms_per_frame + visp.pose_ms_per_frame;
  // ViSP's fit to its own centroids: per frame the RMS over the five dots, and the worst dot.
  std::vector<double> peer_rms;
  double worst_dot = 0;
  size_t worst_frame = 0;
  for (size_t f = 0; f < n; ++f) {
    const auto& m = visp.poses[f];
    artrack::Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r(i, j) = m[static_cast<size_t>(4 * i + j)];
    peer.pose.emplace_back(r, Vec3(m[3], m[7], m[11]));
    peer.ok.push_back(visp.posed[f]);
    if (!visp.posed[f]) continue;
    double sq = 0;
    for (size_t k = 0; k < mire.points.size(); ++k) {
      const Vec3 q = peer.pose[f] * mire.points[k];
      const double e = q.z() > 0 ? (camera.project(q) - Vec2(visp.dots_px[f][k][0],
                                                             visp.dots_px[f][k][1])).norm()
                                 : INFINITY;
      sq += e * e;
      if (e > worst_dot) {
        worst_dot = e;
        worst_frame = f;
      }
    }
    peer_rms.push_back(std::sqrt(sq / static_cast<double>(mire.points.size())));
  }

  // Ours, twice: the scene as written (no first pose: the object is found by the whole-frame
  // search), and from ViSP's first-frame pose given as the initial pose. Blobs are detected in
  // the whole frame, as the pipeline's detection stage does for a bright_blobs target, and the
  // grey frame goes to the tracker only where the pipeline would pass it.
  std::vector<Track> ours;
  std::vector<int> blob_counts(n, 0);
  std::vector<int> dots_among_blobs(n, 0);  // ViSP's dots with one of our blobs within 1 px
  for (int config = 0; config < 2; ++config) {
    artrack::track::TrackingOptions tracking = scene->targets.at(0).tracking;
    if (config == 1) {
      if (!visp.posed[0]) continue;
      tracking.initial_cam_from_target = peer.pose[0];
    }
    const bool blobs = artrack::track::needs_frame_blobs(mire, tracking);
    const bool gray = artrack::track::needs_gray_frame(mire, tracking);
    artrack::detect::BlobOptions blob_options;
    blob_options.bright =
        mire.detector == artrack::detect::TargetModel::PointDetector::bright_blobs;
    Track best;
    for (int rep = 0; rep < repeats; ++rep) {  // the same track each time; the best time kept
      artrack::track::ObjectTracker tracker(mire, tracking, camera);
      artrack::track::TargetState state = tracker.initial_state();
      Track run;
      run.name = config == 0 ? "artrack, scene as written" : "artrack, ViSP's first pose";
      double ms = 0;
      for (size_t f = 0; f < n; ++f) {
        const auto t0 = Clock::now();
        std::vector<cv::Point2d> points;
        if (blobs) points = artrack::detect::detect_blobs(frames[f], blob_options);
        const artrack::track::ObjectTrack r =
            tracker.track(state, points, gray ? &frames[f] : nullptr);
        ms += ms_since(t0);
        blob_counts[f] = static_cast<int>(points.size());
        if (visp.posed[f]) {
          dots_among_blobs[f] = 0;
          for (const auto& d : visp.dots_px[f])
            dots_among_blobs[f] +=
                std::any_of(points.begin(), points.end(), [&](const cv::Point2d& p) {
                  return std::hypot(p.x - d[0], p.y - d[1]) <= 1.0;
                });
        }
        // Posed: a pose artrack vouches for (drawn); uncertain ones are counted apart.
        run.ok.push_back(r.status == artrack::track::TargetStatus::ok && !r.uncertain);
        run.uncertain += r.status == artrack::track::TargetStatus::ok && r.uncertain;
        run.pose.push_back(r.cam_from_target);
      }
      run.ms_per_frame = ms / static_cast<double>(n);
      if (rep == 0 || run.ms_per_frame < best.ms_per_frame) best = std::move(run);
    }
    ours.push_back(std::move(best));
  }

  // The report.
  const auto [fewest, most] = std::minmax_element(blob_counts.begin(), blob_counts.end());
  double mean_blobs = 0;
  for (int c : blob_counts) mean_blobs += c;
  mean_blobs /= static_cast<double>(n);
  const int all_dots = static_cast<int>(std::count(dots_among_blobs.begin(), dots_among_blobs.end(),
                                                   static_cast<int>(mire.points.size())));
  std::printf("ViSP mire-2, %zu frames, %dx%d; camera and layout from data/visp_mire2 (fitted to\n"
              "the images, long side 0.1 m by convention)\n"
              "artrack's bright blobs per frame: %d-%d, mean %.1f; frames where all five of "
              "ViSP's\ndots are among them (within 1 px): %d/%zu\n\n",
              n, frames[0].cols, frames[0].rows, *fewest, *most, mean_blobs, all_dots, n);
  std::printf("peer: ViSP posed %d/%zu; its fit to its own dots: per-frame RMS mean %.3f px, "
              "worst %.3f px; worst single dot %.3f px (frame %zu)\n",
              static_cast<int>(std::count(peer.ok.begin(), peer.ok.end(), true)), n,
              peer_rms.empty() ? NAN : [&] {
                double s = 0;
                for (double v : peer_rms) s += v;
                return s / static_cast<double>(peer_rms.size());
              }(),
              peer_rms.empty() ? NAN : *std::max_element(peer_rms.begin(), peer_rms.end()),
              worst_dot, worst_frame + 1);
  std::printf("      vpDot2 %.3f ms/frame, vpPose %.3f ms/frame\n", visp.track_ms_per_frame,
              visp.pose_ms_per_frame);
  if (!centroids_file.empty()) {
    const auto rows = read_centroids(centroids_file);
    double worst = 0;
    size_t compared = 0;
    for (size_t f = 0; f < std::min(n, rows.size()); ++f) {
      if (!visp.posed[f]) continue;
      ++compared;
      for (size_t k = 0; k < std::min(mire.points.size(), rows[f].size() / 2); ++k)
        worst = std::max(worst, std::hypot(visp.dots_px[f][k][0] - rows[f][2 * k],
                                           visp.dots_px[f][k][1] - rows[f][2 * k + 1]));
    }
    std::printf("      vpDot2 centroids against the derivation's (%s): %zu frames, worst %.3f px\n",
                centroids_file.c_str(), compared, worst);
  }
  std::printf(
      "\nrotation difference to ViSP's pose (deg) and the model points' projected\n"
      "distance to ViSP's (px), over frames both posed; jitter: the rotation's\n"
      "frame-to-frame second difference (deg, mean / RMS over consecutive posed frames)\n\n");
  std::printf("%-30s %9s %8s %8s %8s %8s %17s %9s\n", "tracker", "posed", "rot mean", "rot p99",
              "<=0.3deg", "px mean", "jitter mean/rms", "ms/frame");
  auto row = [&](const Track& t, bool is_peer) {
    const int posed = static_cast<int>(std::count(t.ok.begin(), t.ok.end(), true));
    std::vector<double> rot, px;
    for (size_t f = 0; f < n && !is_peer; ++f) {
      if (!t.ok[f] || !peer.ok[f]) continue;
      rot.push_back(artrack::rotation_error_rad(peer.pose[f].rotation, t.pose[f].rotation) * kDeg);
      double d = 0;
      for (const Vec3& p : mire.points)
        d += (camera.project(t.pose[f] * p) - camera.project(peer.pose[f] * p)).norm();
      px.push_back(d / static_cast<double>(mire.points.size()));
    }
    char mean[16] = "-", p99[16] = "-", within[16] = "-", pxm[16] = "-";
    if (!rot.empty()) {
      double s = 0, sp = 0;
      int close = 0;
      for (size_t k = 0; k < rot.size(); ++k) {
        s += rot[k];
        sp += px[k];
        close += rot[k] <= 0.3;
      }
      std::snprintf(mean, sizeof mean, "%.3f", s / static_cast<double>(rot.size()));
      std::snprintf(p99, sizeof p99, "%.3f", percentile(rot, 99));
      std::snprintf(within, sizeof within, "%.1f%%",
                    100.0 * close / static_cast<double>(rot.size()));
      std::snprintf(pxm, sizeof pxm, "%.3f", sp / static_cast<double>(px.size()));
    }
    const Jitter j = rotation_jitter(t);
    char jitter[32] = "-";
    if (j.triples > 0) std::snprintf(jitter, sizeof jitter, "%.4f/%.4f", j.mean, j.rms);
    char posed_of[24];
    std::snprintf(posed_of, sizeof posed_of, "%d/%zu", posed, n);
    std::printf("%-30s %9s %8s %8s %8s %8s %17s %9.3f\n", t.name.c_str(), posed_of, mean, p99,
                within, pxm, jitter, t.ms_per_frame);
  };
  for (const Track& t : ours) row(t, false);
  row(peer, true);
  for (const Track& t : ours)
    if (t.uncertain > 0)
      std::printf("(%s: %d more frames posed but marked uncertain, not drawn)\n", t.name.c_str(),
                  t.uncertain);

  if (!csv.empty()) {
    std::ofstream out(csv);
    if (!out) {
      std::fprintf(stderr, "mire2_bench: cannot write %s\n", csv.c_str());
      return 1;
    }
    out << "frame,tracker,posed,rx,ry,rz,tx,ty,tz\n";
    out.precision(9);
    auto write = [&](const Track& t, const char* name) {
      for (size_t f = 0; f < n; ++f) {
        const Vec3 rv = artrack::rodrigues_from_rotation(t.pose[f].rotation);
        const Vec3& tv = t.pose[f].translation;
        out << f + 1 << ',' << name << ',' << (t.ok[f] ? 1 : 0) << ',' << rv.x() << ',' << rv.y()
            << ',' << rv.z() << ',' << tv.x() << ',' << tv.y() << ',' << tv.z() << '\n';
      }
    };
    write(peer, "visp");
    if (!ours.empty()) write(ours[0], "artrack");
    if (ours.size() > 1) write(ours[1], "artrack_first_pose");
  }
  return 0;
}
