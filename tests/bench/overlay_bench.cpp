// Throughput of `artrack overlay` on the bundled 640x480 clip, beside a plain sequential loop
// (decode, AprilTag detection, cv::solvePnP, OpenCV line drawing of the same boxes,
// VideoWriter) in the same run. Also artrack with its stages on one thread (--sequential), and
// the bound set by the work per frame on two cores (from artrack's own timing report).
// Usage: overlay_bench [--repeats N]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/targets.hpp"
#include "pipeline/overlay.hpp"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
const std::string kData = ARTRACK_DATA_DIR;

double plain_loop(const std::string& out) {
  const auto start = Clock::now();
  cv::VideoCapture capture(kData + "/sample/sample.mp4", cv::CAP_FFMPEG);
  cv::VideoWriter writer(out, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), 30,
                         cv::Size(640, 480));
  std::string error;
  auto detector = artrack::detect::AprilTagDetector::create({}, &error);
  const cv::Matx33d k(600, 0, 319.5, 0, 600, 239.5, 0, 0, 1);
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

nlohmann::json artrack_run(bool pipelined, const fs::path& dir) {
  artrack::app::OverlayOptions o;
  o.out = (dir / "overlay.mp4").string();
  o.poses = (dir / "poses.csv").string();
  o.timing = (dir / "timing.json").string();
  o.progress = false;
  o.pipelined = pipelined;
  if (artrack::app::run_overlay(o) != 0) return {};
  std::ifstream f(o.timing);
  return nlohmann::json::parse(f);
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 3;
  for (int i = 1; i + 1 < argc; i += 2)
    if (!std::strcmp(argv[i], "--repeats")) repeats = std::atoi(argv[i + 1]);
  const fs::path dir = fs::temp_directory_path() / "artrack_overlay_bench";
  fs::create_directories(dir);
  std::printf("overlay_bench: bundled sample (300 frames, 640x480), best of %d runs each\n\n",
              repeats);
  double best_plain = 0, best_pipe = 0, best_seq = 0, bound = 0, work = 0;
  nlohmann::json best_report;
  for (int r = 0; r < repeats; ++r) {
    best_plain = std::max(best_plain, plain_loop((dir / "plain.mp4").string()));
    const auto seq = artrack_run(false, dir);
    const auto pipe = artrack_run(true, dir);
    if (seq.is_null() || pipe.is_null()) {
      std::fprintf(stderr, "overlay_bench: artrack overlay failed\n");
      return 1;
    }
    best_seq = std::max(best_seq, seq["summary"]["fps"].get<double>());
    const double fps = pipe["summary"]["fps"].get<double>();
    if (fps > best_pipe) {
      best_pipe = fps;
      bound = pipe["summary"]["bound_fps"].get<double>();
      work = pipe["summary"]["process_cpu_per_frame_ms"].get<double>();
      best_report = pipe;
    }
  }
  std::printf("| run | frames/s |\n|---|---|\n");
  std::printf("| plain loop (detect, solvePnP ITERATIVE, cv::line, VideoWriter) | %.1f |\n",
              best_plain);
  std::printf("| artrack overlay --sequential (one thread) | %.1f |\n", best_seq);
  std::printf("| artrack overlay (pipelined) | %.1f |\n", best_pipe);
  std::printf("| bound from artrack's work per frame (%.2f ms of CPU) on 2 cores | %.1f |\n\n",
              work, bound);
  std::printf(
      "artrack / plain loop: %.2fx (goal >= 1.3x); share of the bound: %.0f %% (goal >= 80 %%)\n\n",
      best_pipe / best_plain, 100 * best_pipe / bound);
  std::printf("Stage CPU means in the best pipelined run (ms):");
  for (const char* s : {"decode", "detect", "pose", "render", "composite", "encode"})
    std::printf(" %s %.2f", s,
                best_report["summary"]["steady_state_cpu_ms"][s]["mean"].get<double>());
  std::printf("\nRenderer: %s\n", best_report["renderer"].get<std::string>().c_str());
  return 0;
}
