// Throughput of `artrack overlay` beside a plain sequential loop (decode, AprilTag detection at
// decimate 2, cv::solvePnP ITERATIVE, OpenCV line drawing of the same boxes, mp4v VideoWriter:
// what a user writes first; it ignores lens distortion and draws no 3D) in the same run, on
// three clips: the bundled 640x480 sample, and two made by `artrack synth` (the same board and
// path): 1280x720 through a lens with k1 = -0.25, k2 = 0.08, and 1920x1080. artrack runs
// pipelined with guided tag detection (the default), without it, and on one thread; the
// bound is the work per frame on two cores (from artrack's own timing report). Accuracy: mean
// and worst rotation error against each clip's ground truth, guided and not.
// Usage: overlay_bench [--repeats N] [--clips DIR] [--only NAME]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "artrack/core/metrics.hpp"
#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/detect/targets.hpp"
#include "commands/synth_command.hpp"
#include "pipeline/overlay.hpp"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
const std::string kData = ARTRACK_DATA_DIR;

struct Clip {
  std::string name;
  fs::path dir;  // sample.mp4, calib.yml, scene.json, ground_truth.csv
};

double plain_loop(const Clip& clip, const std::string& out) {
  std::string error;
  const auto calib = artrack::detect::load_calibration((clip.dir / "calib.yml").string(), &error);
  if (!calib) return 0;
  const auto start = Clock::now();
  cv::VideoCapture capture((clip.dir / "sample.mp4").string(), cv::CAP_FFMPEG);
  cv::VideoWriter writer(out, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), 30,
                         cv::Size(calib->image_width, calib->image_height));
  auto detector = artrack::detect::AprilTagDetector::create({}, &error);
  const cv::Matx33d k(calib->camera.fx, 0, calib->camera.cx, 0, calib->camera.fy,
                      calib->camera.cy, 0, 0, 1);
  // The sample's board: tags 0-3, 5 cm, 8 cm apart; two boxes as in the scene.
  std::vector<cv::Point3d> box;
  for (double s : {0.06, 0.03})
    for (int c = 0; c < 8; ++c)
      box.emplace_back((c & 1 ? 0.5 : -0.5) * s, (c & 2 ? 0.5 : -0.5) * s,
                       (c & 4 ? 1.0 : 0.0) * s + (s < 0.05 ? 0.06 : 0.0));
  static constexpr int kEdges[12][2] = {{0, 1}, {1, 3}, {3, 2}, {2, 0}, {4, 5}, {5, 7},
                                        {7, 6}, {6, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  cv::Mat frame, gray;
  int frames = 0;
  while (capture.read(frame)) {
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (const auto& d : detector->detect(gray)) {
      const artrack::Vec3 c(d.id % 2 ? 0.04 : -0.04, d.id < 2 ? 0.04 : -0.04, 0);
      for (int i = 0; i < 4; ++i) {
        const artrack::Vec3 p = c + artrack::detect::tag_corner(0.05, i);
        object.emplace_back(p.x(), p.y(), p.z());
        image.push_back(d.corners[i]);
      }
    }
    if (object.size() >= 4) {
      cv::Mat rvec, tvec;
      cv::solvePnP(object, image, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_ITERATIVE);
      std::vector<cv::Point2d> projected;
      cv::projectPoints(box, rvec, tvec, k, cv::noArray(), projected);
      for (int b = 0; b < 2; ++b)
        for (const auto& e : kEdges)
          cv::line(frame, projected[8 * b + e[0]], projected[8 * b + e[1]],
                   cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
    }
    writer.write(frame);
    ++frames;
  }
  writer.release();
  return frames / std::chrono::duration<double>(Clock::now() - start).count();
}

struct Run {
  nlohmann::json timing;
  double mean_rot_deg = 0, max_rot_deg = 0;
  long posed = 0;
};

Run artrack_run(const Clip& clip, bool pipelined, bool guided, const fs::path& dir) {
  artrack::app::OverlayOptions o;
  o.video = (clip.dir / "sample.mp4").string();
  o.calib = (clip.dir / "calib.yml").string();
  o.scene = (clip.dir / "scene.json").string();
  o.out = (dir / "overlay.mp4").string();
  o.poses = (dir / "poses.csv").string();
  o.timing = (dir / "timing.json").string();
  o.progress = false;
  o.pipelined = pipelined;
  o.guide.enabled = guided;
  artrack::app::OverlayReport report;
  o.report = &report;
  std::ostringstream log;  // the closing line of each run would interleave with the table
  o.log = &log;
  Run run;
  if (artrack::app::run_overlay(o) != 0) return run;
  run.timing = nlohmann::json::parse(report.timing_json);
  const auto truth = artrack::app::read_ground_truth((clip.dir / "ground_truth.csv").string());
  double sum = 0;
  for (const auto& row : report.rows) {
    const auto t = truth.find(row.frame);
    if (!row.ok() || t == truth.end()) continue;
    const double e =
        artrack::rotation_error_rad(t->second.rotation, row.cam_from_target.rotation) * 180 / M_PI;
    sum += e;
    run.max_rot_deg = std::max(run.max_rot_deg, e);
    ++run.posed;
  }
  run.mean_rot_deg = run.posed ? sum / static_cast<double>(run.posed) : 0;
  return run;
}

// The clip made once into `clips` (synth is deterministic: same options, same clip).
bool make_clip(const Clip& clip, int width, int height, double k1, double k2) {
  if (fs::exists(clip.dir / "ground_truth.csv") && fs::exists(clip.dir / "scene.json")) return true;
  artrack::app::SynthOptions s;
  s.out_dir = clip.dir.string();
  s.width = width;
  s.height = height;
  s.k1 = k1;
  s.k2 = k2;
  std::fprintf(stderr, "overlay_bench: making %s (once)\n", clip.name.c_str());
  return artrack::app::run_synth(s) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 3;
  fs::path clips = fs::temp_directory_path() / "artrack_overlay_bench" / "clips";
  std::string only;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--repeats")) repeats = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--clips")) clips = argv[i + 1];
    if (!std::strcmp(argv[i], "--only")) only = argv[i + 1];
  }
  const fs::path dir = fs::temp_directory_path() / "artrack_overlay_bench";
  fs::create_directories(dir);
  std::vector<Clip> all = {{"640x480 (bundled sample)", kData + "/sample"},
                           {"1280x720, k1 -0.25 k2 0.08", clips / "720p_distorted"},
                           {"1920x1080", clips / "1080p"}};
  if (!make_clip(all[1], 1280, 720, -0.25, 0.08) || !make_clip(all[2], 1920, 1080, 0, 0)) {
    std::fprintf(stderr, "overlay_bench: cannot make the clips\n");
    return 1;
  }
  std::printf("overlay_bench: 300 frames a clip, best of %d runs each, frames/s\n\n", repeats);
  std::printf("| clip | plain loop | artrack --sequential | artrack, full-frame detection | "
              "artrack | bound (work on 2 cores) | artrack / plain | share of bound | "
              "guided frames | rot. error mean / max, guided (deg) | the same, full-frame |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::vector<nlohmann::json> reports;
  for (const Clip& clip : all) {
    if (!only.empty() && clip.name.find(only) == std::string::npos) continue;
    double plain = 0, seq = 0, full = 0, guided = 0;
    Run best, best_full;
    for (int r = 0; r < repeats; ++r) {
      plain = std::max(plain, plain_loop(clip, (dir / "plain.mp4").string()));
      const Run s = artrack_run(clip, false, true, dir);
      const Run f = artrack_run(clip, true, false, dir);
      const Run g = artrack_run(clip, true, true, dir);
      if (s.timing.is_null() || f.timing.is_null() || g.timing.is_null()) {
        std::fprintf(stderr, "overlay_bench: artrack overlay failed on %s\n", clip.name.c_str());
        return 1;
      }
      seq = std::max(seq, s.timing["summary"]["fps"].get<double>());
      if (f.timing["summary"]["fps"].get<double>() > full) {
        full = f.timing["summary"]["fps"].get<double>();
        best_full = f;
      }
      if (g.timing["summary"]["fps"].get<double>() > guided) {
        guided = g.timing["summary"]["fps"].get<double>();
        best = g;
      }
    }
    const double bound = best.timing["summary"]["bound_fps"].get<double>();
    std::printf("| %s | %.1f | %.1f | %.1f | %.1f | %.1f | %.2fx | %.0f %% | %ld of %ld | "
                "%.4f / %.4f (%ld posed) | %.4f / %.4f (%ld posed) |\n",
                clip.name.c_str(), plain, seq, full, guided, bound, guided / plain,
                100 * guided / bound, best.timing["tag_detection"]["guided_frames"].get<long>(),
                best.timing["summary"]["frames"].get<long>(), best.mean_rot_deg, best.max_rot_deg,
                best.posed, best_full.mean_rot_deg, best_full.max_rot_deg, best_full.posed);
    std::fflush(stdout);
    reports.push_back(best.timing);
    reports.back()["clip"] = clip.name;
    reports.back()["full_frame_detect_ms"] =
        best_full.timing["summary"]["steady_state_cpu_ms"]["detect"]["mean"];
  }
  std::printf("\nStage CPU means in the best guided run (ms); detection without guidance beside it:\n");
  for (const auto& r : reports) {
    std::printf("- %s:", r["clip"].get<std::string>().c_str());
    for (const char* st : {"decode", "detect", "pose", "render", "composite", "encode"})
      std::printf(" %s %.2f", st, r["summary"]["steady_state_cpu_ms"][st]["mean"].get<double>());
    std::printf(" (full-frame detect %.2f)\n", r["full_frame_detect_ms"].get<double>());
  }
  if (!reports.empty())
    std::printf("Renderer: %s\n", reports.front()["renderer"].get<std::string>().c_str());
  return 0;
}
