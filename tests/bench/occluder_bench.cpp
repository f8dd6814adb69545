// Guided tag detection against the whole-frame scan on occluder clips: a 2x2 tag36h11 board
// (tests/common/tag_board_render.hpp) at 1280x720 through a barrel lens (k1 = -0.25,
// k2 = 0.08), a hand's tremor and a few jerks of the aim, and a card held 2 cm above the board
// whose straight edge sweeps across it, covering the tags one by one and uncovering them one by
// one (tag 2, 0, 3, 1), twice. Each clip is rendered with its ground truth, then `artrack
// overlay` runs on it twice, by default and with --no-guided-detection (--sequential: the same
// plans as pipelined); per clip and act: mean and p95 rotation error of both runs, and the
// frames where the guided run solved the board from fewer tags than the full scan.
// Also, in process, the detection alone (this build's guide): the guided corners against the
// whole-frame scan's, frame by frame.
// Usage: occluder_bench [--artrack PATH] [--out-dir DIR] [--clips N] [--frames N] [--verbose] [--corners-only]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "artrack/core/metrics.hpp"
#include "artrack/core/synthetic.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/detect/tag_guide.hpp"
#include "common/tag_board_render.hpp"

namespace fs = std::filesystem;
using artrack::Pose;
using artrack::Vec3;

namespace {

constexpr double kFps = 30;

// The card's edge runs along t, the card covers the board points p with n.p > edge (n at 27
// degrees: the tags' centres project on it at -0.053 (tag 2), -0.018 (0), 0.018 (3), 0.053
// (1); a tag is whole in view once the edge is 0.042 beyond its centre).
double card_edge(long f, long frames) {
  const double open = 0.20, closed = -0.03, half_open = 0.03;
  const double u = static_cast<double>(f) / static_cast<double>(frames);  // 0..1
  const auto ramp = [](double x, double a, double b, double from, double to) {
    return from + (to - from) * std::clamp((x - a) / (b - a), 0.0, 1.0);
  };
  if (u < 0.125) return open;
  if (u < 0.375) return ramp(u, 0.125, 0.375, open, closed);  // covered one by one: 1 3 0 2
  if (u < 0.42) return closed;
  if (u < 0.75) return ramp(u, 0.42, 0.75, closed, open);  // uncovered one by one: 2 0 3 1
  if (u < 0.875) return ramp(u, 0.75, 0.875, open, half_open);
  return ramp(u, 0.875, 1.0, half_open, open);
}

struct Clip {
  fs::path dir;
  long frames = 0;
};

Clip make_clip(const fs::path& dir, int seed, long frames) {
  fs::create_directories(dir);
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::uniform_real_distribution<double> u(0, 1);
  const cv::Size size(1280, 720);
  artrack::detect::Calibration calib;
  calib.image_width = size.width;
  calib.image_height = size.height;
  calib.camera.fx = calib.camera.fy = 1000;
  calib.camera.cx = (size.width - 1) / 2.0;
  calib.camera.cy = (size.height - 1) / 2.0;
  calib.camera.dist = {-0.25, 0.08, 0, 0, 0};
  std::string error;
  artrack::detect::save_calibration((dir / "calib.yml").string(), calib, &error);
  std::ofstream(dir / "scene.json") << R"({"targets": [
  {"name": "board", "type": "tag_board", "family": "tag36h11", "tags": [
    {"id": 0, "size": 0.05, "position": [-0.04,  0.04, 0]},
    {"id": 1, "size": 0.05, "position": [ 0.04,  0.04, 0]},
    {"id": 2, "size": 0.05, "position": [-0.04, -0.04, 0]},
    {"id": 3, "size": 0.05, "position": [ 0.04, -0.04, 0]}]}],
 "objects": [{"type": "box", "target": "board", "size": [0.05, 0.05, 0.05], "position": [0, 0, 0],
   "color": [0.15, 0.55, 1.0], "opacity": 0.55}]}
)";
  const artrack::testing::TagBoard board;
  const artrack::testing::Lens lens(calib.camera, size);
  cv::VideoWriter writer((dir / "clip.mp4").string(), cv::CAP_FFMPEG,
                         cv::VideoWriter::fourcc('m', 'p', '4', 'v'), kFps, size);
  std::ofstream truth(dir / "ground_truth.csv");
  truth << "frame,time_s,rx,ry,rz,tx,ty,tz\n";
  // Per clip: distance, the path's phase, the tremor's amplitude; jerks at random frames.
  const double distance0 = 0.36 + 0.10 * u(rng), phase = 6.283 * u(rng);
  const double shake_deg = 0.8 + 0.8 * u(rng);
  std::vector<std::pair<long, Vec3>> jerks;
  for (int j = 0; j < 6; ++j)
    jerks.emplace_back(static_cast<long>(u(rng) * static_cast<double>(frames)),
                       Vec3(0.02 * (u(rng) - 0.5), 0.02 * (u(rng) - 0.5), 0));
  const double angle = 27 * std::numbers::pi / 180;
  const Vec3 n(std::cos(angle), std::sin(angle), 0), t(-std::sin(angle), std::cos(angle), 0);
  for (long f = 0; f < frames; ++f) {
    const double time = static_cast<double>(f) / kFps;
    const double a = 2 * std::numbers::pi * time / 8 + phase;
    const double distance = distance0 + 0.04 * std::sin(2 * a);
    const double azimuth = -std::numbers::pi / 2 + 0.4 * std::sin(a);
    const double elevation = 1.15 + 0.12 * std::sin(3 * a + 1);
    const Vec3 eye(distance * std::cos(elevation) * std::cos(azimuth),
                   distance * std::cos(elevation) * std::sin(azimuth),
                   distance * std::sin(elevation));
    const double reach = distance * std::tan(shake_deg * std::numbers::pi / 180);
    const double w = 2 * std::numbers::pi * time;
    Vec3 aim = reach * Vec3((std::sin(4.3 * w + 0.3) + 0.6 * std::sin(6.1 * w + 1.1)) / 1.6,
                            (std::cos(3.7 * w) + 0.5 * std::sin(5.3 * w + 2.0)) / 1.5, 0.0);
    for (const auto& [at, jump] : jerks)  // a jerk of the hand, settling over ~5 frames
      if (f >= at) aim += jump * std::exp(-static_cast<double>(f - at) / 5.0);
    const Pose cam_from_board = artrack::synthetic::look_at(eye, aim);
    artrack::testing::Occluder card;
    const double e = card_edge(f, frames);
    const Vec3 lift(0, 0, 0.02);
    card.polygons = {{e * n - 0.25 * t + lift, e * n + 0.25 * t + lift,
                      (e + 0.3) * n + 0.25 * t + lift, (e + 0.3) * n - 0.25 * t + lift}};
    const cv::Mat frame = artrack::testing::render_board(board, calib.camera, cam_from_board,
                                                         size, rng, 0.7, 2.0, &card, &lens);
    writer.write(frame);
    const Vec3 r = artrack::rodrigues_from_rotation(cam_from_board.rotation);
    char line[256];
    std::snprintf(line, sizeof line, "%ld,%.6f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f\n", f, time, r.x(),
                  r.y(), r.z(), cam_from_board.translation.x(), cam_from_board.translation.y(),
                  cam_from_board.translation.z());
    truth << line;
  }
  return {dir, frames};
}

// Detection alone, in process, as the pipeline plans it (lag 2, the board's predictor): per
// frame, the guided detection against the whole-frame scan, tag by tag and corner by corner.
struct CornerCheck {
  long frames = 0, guided = 0, fewer = 0;
  double worst_px = 0;
  long worst_frame = -1;
};
CornerCheck check_corners(const fs::path& dir, bool verbose) {
  CornerCheck c;
  std::string error;
  const auto calib = artrack::detect::load_calibration((dir / "calib.yml").string(), &error);
  auto detector = artrack::detect::AprilTagDetector::create({}, &error);
  const std::vector<artrack::detect::TargetModel> targets = {artrack::testing::TagBoard::model()};
  cv::VideoCapture video((dir / "clip.mp4").string(), cv::CAP_FFMPEG);
  cv::Mat frame, gray;
  artrack::detect::TagGuide guide({}, {1280, 720}, 2, 2);
  guide.set_predictor([&](const std::vector<artrack::detect::TagDetection>& found) {
    return artrack::detect::predict_tag_quads(targets, calib->camera, found);
  });
  for (long f = 0; video.read(frame); ++f, ++c.frames) {
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    const auto whole = detector->detect(gray);
    const auto plan = guide.plan(f);
    const auto found = plan.full ? whole : guide.detect(*detector, gray, plan);
    guide.record(f, plan, found);
    if (plan.full) continue;
    ++c.guided;
    if (found.size() < whole.size()) ++c.fewer;
    for (const auto& w : whole)
      for (const auto& g : found) {
        if (g.id != w.id) continue;
        for (int k = 0; k < 4; ++k) {
          const double d = cv::norm(g.corners[k] - w.corners[k]);
          if (d > c.worst_px) c.worst_px = d, c.worst_frame = f;
          if (verbose && d > 0.01)
            std::fprintf(stderr, "frame %ld tag %d corner %d: guided (%.3f %.3f) whole (%.3f %.3f)\n", f,
                         w.id, k, g.corners[k].x, g.corners[k].y, w.corners[k].x, w.corners[k].y);
        }
      }
  }
  return c;
}

struct Row {
  bool ok = false;
  Pose pose;
  int points = 0;
};

std::map<long, Row> read_poses(const fs::path& path) {
  std::map<long, Row> rows;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string tok; std::getline(ss, tok, ',');) f.push_back(tok);
    if (f.size() < 13 || f[2] != "board") continue;
    Row r;
    r.ok = f[3] == "ok";
    if (r.ok) {
      r.pose = Pose(artrack::rotation_from_rodrigues({std::stod(f[5]), std::stod(f[6]), std::stod(f[7])}),
                    Vec3(std::stod(f[8]), std::stod(f[9]), std::stod(f[10])));
      r.points = std::stoi(f[12]);
    }
    rows[std::stol(f[0])] = r;
  }
  return rows;
}

std::map<long, Pose> read_truth(const fs::path& path) {
  std::map<long, Pose> truth;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    long f;
    double time, r[3], p[3];
    if (s >> f >> time >> r[0] >> r[1] >> r[2] >> p[0] >> p[1] >> p[2])
      truth[f] = Pose(artrack::rotation_from_rodrigues({r[0], r[1], r[2]}), Vec3(p[0], p[1], p[2]));
  }
  return truth;
}

struct Stats {
  double mean = 0, p95 = 0;
  long n = 0;
};
Stats stats(std::vector<double> v) {
  Stats s;
  s.n = static_cast<long>(v.size());
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  std::sort(v.begin(), v.end());
  s.p95 = v[static_cast<size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1];
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string artrack = "build/app/artrack";
  fs::path out = "out/occluder_bench";
  int clips = 3;
  bool verbose = false, corners_only = false;
  long frames = 240;
  for (int i = 1; i < argc; i += 2) {
    if (!std::strcmp(argv[i], "--verbose") || !std::strcmp(argv[i], "--corners-only")) {
      (argv[i][2] == 'v' ? verbose : corners_only) = true;
      --i;
      continue;
    }
    if (i + 1 >= argc) break;
    if (!std::strcmp(argv[i], "--artrack")) artrack = argv[i + 1];
    else if (!std::strcmp(argv[i], "--out-dir")) out = argv[i + 1];
    else if (!std::strcmp(argv[i], "--clips")) clips = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--frames")) frames = std::atol(argv[i + 1]);
    else {
      std::fprintf(stderr, "usage: occluder_bench [--artrack PATH] [--out-dir DIR] [--clips N] [--frames N] [--verbose] [--corners-only]\n");
      return 2;
    }
  }
  std::printf("| clip | act | frames | guided mean / p95 deg | full scan mean / p95 deg | "
              "guided / full (mean) | frames guided found fewer tags |\n|---|---|---|---|---|---|---|\n");
  for (int c = 0; c < clips; ++c) {
    const fs::path dir = out / ("clip" + std::to_string(c + 1));
    if (!fs::exists(dir / "clip.mp4") || !fs::exists(dir / "ground_truth.csv")) make_clip(dir, c + 1, frames);
    const CornerCheck cc = check_corners(dir, verbose);
    std::fprintf(stderr, "clip %d, detection alone: %ld of %ld frames guided, %ld with fewer tags than the whole-frame scan, worst corner %.4f px (frame %ld)\n",
                 c + 1, cc.guided, cc.frames, cc.fewer, cc.worst_px, cc.worst_frame);
    if (corners_only) continue;
    std::map<long, Row> runs[2];
    for (int guided = 0; guided < 2; ++guided) {
      const fs::path run = dir / (guided ? "guided" : "full");
      fs::create_directories(run);
      const std::string cmd = "'" + artrack + "' overlay --sequential --no-progress --video '" +
                              (dir / "clip.mp4").string() + "' --calib '" + (dir / "calib.yml").string() +
                              "' --scene '" + (dir / "scene.json").string() + "' --out '" +
                              (run / "overlay.mp4").string() + "' --poses '" + (run / "poses.csv").string() +
                              "' --timing '" + (run / "timing.json").string() + "'" +
                              (guided ? "" : " --no-guided-detection") + " 2>/dev/null";
      if (std::system(cmd.c_str()) != 0) {
        std::fprintf(stderr, "failed: %s\n", cmd.c_str());
        return 1;
      }
      runs[guided] = read_poses(run / "poses.csv");
    }
    const auto truth = read_truth(dir / "ground_truth.csv");
    const long n = static_cast<long>(truth.size());
    struct Act {
      const char* name;
      long from, to;
    };
    const Act acts[] = {{"whole clip", 0, n},
                        {"occluded (first sweep)", n / 8, n * 3 / 4},
                        {"second sweep", n * 3 / 4, n}};
    for (const Act& act : acts) {
      std::vector<double> e[2];
      long fewer = 0;
      std::string which;
      for (long f = act.from; f < act.to; ++f) {
        const Row& g = runs[1][f];
        const Row& w = runs[0][f];
        if ((g.ok ? g.points : 0) < (w.ok ? w.points : 0)) {
          ++fewer;
          if (which.size() < 60) which += (which.empty() ? "" : " ") + std::to_string(f);
        }
        if (!g.ok || !w.ok || !truth.count(f)) continue;
        for (int k = 0; k < 2; ++k)
          e[k].push_back(artrack::rotation_error_rad(truth.at(f).rotation, runs[k][f].pose.rotation) *
                         180 / std::numbers::pi);
      }
      const Stats sg = stats(e[1]), sf = stats(e[0]);
      std::printf("| %d | %s | %ld (%ld posed) | %.4f / %.4f | %.4f / %.4f | %.3f | %ld%s%s |\n", c + 1,
                  act.name, act.to - act.from, sg.n, sg.mean, sg.p95, sf.mean, sf.p95,
                  sg.mean / std::max(sf.mean, 1e-12), fewer, which.empty() ? "" : ": ", which.c_str());
    }
  }
  return 0;
}
