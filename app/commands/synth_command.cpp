#include "commands/synth_command.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <optional>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <sstream>

#include "artrack/core/pose.hpp"
#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/calibration.hpp"
#include "pipeline/exit_codes.hpp"
#include "pipeline/output_files.hpp"
#include "pipeline/stop_signals.hpp"

namespace artrack::app {

namespace {

// The world is the board's plane z = 0, board frame: x right, y up, z towards the viewer
// (docs/DESIGN.md's tag frame). Its texture covers kPlaneWidth x kPlaneHeight metres.
constexpr double kPlaneWidth = 1.20, kPlaneHeight = 0.90;
// 3200 px/m makes a tag cell (6.25 mm) exactly 20 texture pixels: with a fractional cell size the
// nearest-neighbour painting would grow the black squares by one texture pixel (measured).
constexpr double kPixelsPerMetre = 3200.0;
constexpr double kTagSize = 0.05;     // black square edge
constexpr double kTagSpacing = 0.08;  // centre to centre
const int kTagIds[4] = {0, 1, 2, 3};  // top-left, top-right, bottom-left, bottom-right

Vec3 tag_centre(int index) {
  const double h = kTagSpacing / 2;
  return {index % 2 ? h : -h, index < 2 ? h : -h, 0.0};
}

// A wood-like table: low-frequency colour noise, grain, a few darker knots.
cv::Mat table_texture(std::mt19937& rng, int w, int h) {
  cv::Mat noise(h / 16, w / 16, CV_32FC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(1));
  cv::Mat low;
  cv::resize(noise, low, cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
  cv::Mat grain(h, w / 8, CV_32FC1);
  cv::randn(grain, 0, 1);
  cv::resize(grain, grain, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
  cv::Mat out(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const cv::Vec3f n = low.at<cv::Vec3f>(y, x);
      const float g = grain.at<float>(y, x);
      const float base = 150 + 18 * n[0] + 10 * g;
      out.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(base * 0.55f + 6 * n[1]),
                                          cv::saturate_cast<uchar>(base * 0.78f + 6 * n[2]),
                                          cv::saturate_cast<uchar>(base));
    }
  std::uniform_int_distribution<int> ux(0, w - 1), uy(0, h - 1), ur(10, 40);
  for (int i = 0; i < 25; ++i)
    cv::circle(out, {ux(rng), uy(rng)}, ur(rng), cv::Scalar(60, 85, 110), cv::FILLED, cv::LINE_AA);
  cv::GaussianBlur(out, out, cv::Size(0, 0), 3.0);
  return out;
}

// Paints a tag so that its black square spans `size` metres around `centre` on the plane.
void paint_tag(cv::Mat& plane, const detect::TagImage& tag, const Vec3& centre, double size) {
  const double cell = size / tag.width_at_border * kPixelsPerMetre;  // texture px per cell
  const int px = static_cast<int>(std::lround(cell * tag.total_width));
  cv::Mat big;
  cv::resize(tag.cells, big, cv::Size(px, px), 0, 0, cv::INTER_NEAREST);
  cv::cvtColor(big, big, cv::COLOR_GRAY2BGR);
  const double u = (centre.x() + kPlaneWidth / 2) * kPixelsPerMetre - px / 2.0;
  const double v = (kPlaneHeight / 2 - centre.y()) * kPixelsPerMetre - px / 2.0;
  big.copyTo(
      plane(cv::Rect(static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v)), px, px)));
}

Pose look_at(const Vec3& eye_in_board, const Vec3& target_in_board) {
  const Vec3 z = (target_in_board - eye_in_board).normalized();
  const Vec3 x = z.cross(Vec3::UnitY()).normalized();
  const Vec3 y = z.cross(x);
  Mat3 board_from_cam;
  board_from_cam.col(0) = x;
  board_from_cam.col(1) = y;
  board_from_cam.col(2) = z;
  const Mat3 r = board_from_cam.transpose();
  return Pose(r, -r * eye_in_board);
}

// The options' ranges; false after saying on stderr which is out of range.
bool synth_options_ok(const SynthOptions& o) {
  if (!(o.seconds > 0 && o.seconds <= 3600) || !(o.fps > 0 && o.fps <= 240) ||
      o.seconds * o.fps < 1) {
    std::cerr << "synth: --seconds must be in (0, 3600] and --fps in (0, 240], for at least one "
                 "frame\n";
    return false;
  }
  if (!(o.shake_deg >= 0 && o.shake_deg <= 10) || !(o.distance_scale >= 0.5 && o.distance_scale <= 5)) {
    std::cerr << "synth: --shake in 0..10 degrees, --distance-scale in 0.5..5\n";
    return false;
  }
  if (o.width < 64 || o.width > 7680 || o.height < 64 || o.height > 4320 || o.focal < 0 ||
      !(std::abs(o.k1) <= 1 && std::abs(o.k2) <= 1)) {
    std::cerr << "synth: --width 64..7680, --height 64..4320, --focal >= 0, |--k1|, |--k2| <= 1\n";
    return false;
  }
  if (o.codec.size() != 4) {
    std::cerr << "--codec: must be a four-character code (mp4v, avc1, MJPG)\n";
    return false;
  }
  return true;
}

// The board's plane texture: the table, a white card, the four tags (none where libapriltag
// cannot make the tag images).
std::optional<cv::Mat> board_plane(std::mt19937& rng) {
  const int tw = static_cast<int>(kPlaneWidth * kPixelsPerMetre);
  const int th = static_cast<int>(kPlaneHeight * kPixelsPerMetre);
  cv::Mat plane = table_texture(rng, tw, th);
  {
    // A white card under the tags.
    const double half = kTagSpacing / 2 + kTagSize * 0.85;
    const cv::Point a(static_cast<int>((kPlaneWidth / 2 - half) * kPixelsPerMetre),
                      static_cast<int>((kPlaneHeight / 2 - half) * kPixelsPerMetre));
    const cv::Point b(static_cast<int>((kPlaneWidth / 2 + half) * kPixelsPerMetre),
                      static_cast<int>((kPlaneHeight / 2 + half) * kPixelsPerMetre));
    cv::rectangle(plane, a, b, cv::Scalar(235, 238, 240), cv::FILLED);
  }
  for (int i = 0; i < 4; ++i) {
    const auto tag = detect::tag_image("tag36h11", kTagIds[i]);
    if (!tag) {
      std::cerr << "synth: cannot make tag36h11 images\n";
      return std::nullopt;
    }
    paint_tag(plane, *tag, tag_centre(i), kTagSize);
  }
  return plane;
}

// A texture for the virtual faces: a colour checker with a frame.
cv::Mat face_texture() {
  cv::Mat texture(256, 256, CV_8UC3);
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x)
      texture.at<cv::Vec3b>(y, x) =
          ((x / 32 + y / 32) % 2)
              ? cv::Vec3b(40, 140, 230)
              : cv::Vec3b(static_cast<uchar>(x), 200, static_cast<uchar>(255 - y));
  cv::rectangle(texture, {0, 0}, {255, 255}, cv::Scalar(20, 20, 20), 10);
  cv::putText(texture, "artrack", {30, 140}, cv::FONT_HERSHEY_SIMPLEX, 1.4,
              cv::Scalar(255, 255, 255), 3, cv::LINE_AA);
  return texture;
}

// The clip's camera: the sample's focal length scaled to the width (or --focal), the principal
// point at the centre, --k1 and --k2.
detect::Calibration synth_calibration(const SynthOptions& o) {
  detect::Calibration calib;
  calib.image_width = o.width;
  calib.image_height = o.height;
  calib.camera.fx = calib.camera.fy = o.focal > 0 ? o.focal : 600.0 * o.width / 640.0;
  calib.camera.cx = (o.width - 1) / 2.0;
  calib.camera.cy = (o.height - 1) / 2.0;
  calib.camera.dist = {o.k1, o.k2, 0, 0, 0};
  return calib;
}

// With distortion, each output pixel takes the pinhole image at its undistorted position: the
// maps from output pixels to pinhole ones (left empty without distortion).
void distortion_maps(const SynthOptions& o, const detect::Calibration& calib, cv::Mat& distort_x,
                     cv::Mat& distort_y) {
  if (o.k1 != 0 || o.k2 != 0) {
    std::vector<cv::Point2f> pixels;
    pixels.reserve(static_cast<size_t>(o.width) * o.height);
    for (int y = 0; y < o.height; ++y)
      for (int x = 0; x < o.width; ++x) pixels.emplace_back(static_cast<float>(x), static_cast<float>(y));
    std::vector<cv::Point2f> ideal;
    const cv::Mat k = detect::camera_matrix(calib.camera);
    cv::undistortPoints(pixels, ideal, k, detect::distortion_vector(calib.camera), cv::noArray(), k);
    distort_x.create(o.height, o.width, CV_32F);
    distort_y.create(o.height, o.width, CV_32F);
    for (int y = 0; y < o.height; ++y)
      for (int x = 0; x < o.width; ++x) {
        distort_x.at<float>(y, x) = ideal[static_cast<size_t>(y) * o.width + x].x;
        distort_y.at<float>(y, x) = ideal[static_cast<size_t>(y) * o.width + x].y;
      }
  }
}

// The camera at time t of the clip (cam_from_board).
Pose camera_at(const SynthOptions& o, double t) {
  const double a = 2 * std::numbers::pi * t / o.seconds;
  // A smooth loop: the camera circles above the board, closing in and backing off, with a
  // little hand-held wobble of the aim point.
  const double distance = (0.42 + 0.10 * std::sin(a * 2 + 0.4)) * o.distance_scale;
  const double azimuth = 0.55 * std::sin(a) - std::numbers::pi / 2;
  const double elevation = 0.95 + 0.22 * std::sin(a * 3 + 1.0);
  const Vec3 eye(distance * std::cos(elevation) * std::cos(azimuth),
                 distance * std::cos(elevation) * std::sin(azimuth),
                 distance * std::sin(elevation));
  Vec3 aim(0.012 * std::sin(a * 5), 0.010 * std::cos(a * 4), 0.0);
  if (o.shake_deg > 0) {  // a hand's tremor: a few incommensurate tones between 3 and 7 Hz
    const double reach = distance * std::tan(o.shake_deg * std::numbers::pi / 180);
    const double w = 2 * std::numbers::pi * t;
    aim += reach * Vec3((std::sin(4.3 * w + 0.3) + 0.6 * std::sin(6.1 * w + 1.1)) / 1.6,
                        (std::cos(3.7 * w) + 0.5 * std::sin(5.3 * w + 2.0)) / 1.5, 0.0);
  }
  return look_at(eye, aim);
}

// The scene: the board and the virtual objects of the paper's AR experiments.
const char* scene_json() {
  return R"({
  "targets": [
    {"name": "board", "type": "tag_board", "family": "tag36h11",
     "tags": [
      {"id": 0, "size": 0.05, "position": [-0.04,  0.04, 0]},
      {"id": 1, "size": 0.05, "position": [ 0.04,  0.04, 0]},
      {"id": 2, "size": 0.05, "position": [-0.04, -0.04, 0]},
      {"id": 3, "size": 0.05, "position": [ 0.04, -0.04, 0]}]}
  ],
  "objects": [
    {"type": "box", "target": "board", "size": [0.06, 0.06, 0.06], "position": [0, 0, 0],
     "color": [0.15, 0.55, 1.0], "opacity": 0.55, "edge_color": [1, 1, 1], "edge_width": 2,
     "texture": "texture.png", "textured_faces": ["top"]},
    {"type": "box", "target": "board", "size": [0.03, 0.03, 0.03], "position": [0, 0, 0.06],
     "color": [1.0, 0.45, 0.1], "opacity": 0.9, "edge_color": [0.1, 0.1, 0.1], "edge_width": 2},
    {"type": "textured_quad", "target": "board", "texture": "texture.png",
     "width": 0.07, "height": 0.07, "position": [0.13, 0, 0], "opacity": 0.9}
  ]
}
)";
}

// The clip's frames: the board's plane seen from the camera, rendered at 2x and area-averaged
// down, distorted by the lens, blurred and with sensor noise.
class FrameMaker {
 public:
  FrameMaker(const SynthOptions& o, const cv::Mat& plane, const detect::Calibration& calib,
             cv::Mat distort_x, cv::Mat distort_y)
      : o_(o), plane_(plane), distort_x_(std::move(distort_x)), distort_y_(std::move(distort_y)),
        noise_(0.0f, static_cast<float>(o.noise_sigma)), noisy_(o.height, o.width, CV_32FC3) {
    // Pixel i of the output covers 2i and 2i+1 of the supersampled image, whose centre is at
    // 2i + 0.5.
    k_ss_ << calib.camera.fx * kSs, 0, calib.camera.cx * kSs + (kSs - 1) / 2.0, 0,
        calib.camera.fy * kSs, calib.camera.cy * kSs + (kSs - 1) / 2.0, 0, 0, 1;
    // Texture pixel (u, v) -> board point: its centre at X = (u + 0.5) / ppm - W / 2.
    board_from_texture_ << 1 / kPixelsPerMetre, 0, 0.5 / kPixelsPerMetre - kPlaneWidth / 2, 0,
        -1 / kPixelsPerMetre, kPlaneHeight / 2 - 0.5 / kPixelsPerMetre, 0, 0, 1;
  }

  // The frame seen from `cam_from_board`; the noise drawn from `rng`.
  const cv::Mat& frame(const Pose& cam_from_board, std::mt19937& rng) {
    Mat3 rt;
    rt.col(0) = cam_from_board.rotation.col(0);
    rt.col(1) = cam_from_board.rotation.col(1);
    rt.col(2) = cam_from_board.translation;
    const Mat3 h = k_ss_ * rt * board_from_texture_;
    cv::Matx33d hm;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) hm(r, c) = h(r, c);
    cv::warpPerspective(plane_, big_, hm, cv::Size(o_.width * kSs, o_.height * kSs),
                        cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(70, 70, 70));
    cv::resize(big_, frame_, cv::Size(o_.width, o_.height), 0, 0, cv::INTER_AREA);
    if (!distort_x_.empty()) {
      cv::Mat pinhole = frame_.clone();
      cv::remap(pinhole, frame_, distort_x_, distort_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                cv::Scalar(70, 70, 70));
    }
    cv::GaussianBlur(frame_, frame_, cv::Size(0, 0), o_.blur_sigma);
    frame_.convertTo(noisy_, CV_32FC3);
    for (int y = 0; y < noisy_.rows; ++y)
      for (int x = 0; x < noisy_.cols; ++x) {
        cv::Vec3f& p = noisy_.at<cv::Vec3f>(y, x);
        p += cv::Vec3f(noise_(rng), noise_(rng), noise_(rng));
      }
    noisy_.convertTo(frame_, CV_8UC3);
    return frame_;
  }

 private:
  static constexpr int kSs = 2;  // supersampling factor
  const SynthOptions& o_;
  const cv::Mat& plane_;
  cv::Mat distort_x_, distort_y_;
  std::normal_distribution<float> noise_;
  Mat3 k_ss_, board_from_texture_;
  cv::Mat big_, frame_, noisy_;
};

// One ground-truth row: frame, time, cam_from_board as Rodrigues vector and translation.
std::string truth_row(int f, double t, const Pose& cam_from_board) {
  const Vec3 rvec = rodrigues_from_rotation(cam_from_board.rotation);
  char line[256];
  std::snprintf(line, sizeof line, "%d,%.6f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f\n", f, t, rvec.x(),
                rvec.y(), rvec.z(), cam_from_board.translation.x(),
                cam_from_board.translation.y(), cam_from_board.translation.z());
  return line;
}

// 128 + the signal, with one line, once SIGINT / SIGTERM has come (the staged outputs are then
// removed by their destructors: nothing final is written); else 0.
int synth_stopped(const SynthOptions& o, int frames_done) {
  const int sig = o.stop_signal ? o.stop_signal->load() : 0;
  if (sig == 0) return 0;
  std::cerr << "synth: stopped by " << stop_signal_name(sig);
  if (frames_done >= 0) std::cerr << " after " << frames_done << " frames";
  std::cerr << "; no output written\n";
  return 128 + sig;
}

// Stages `path` (a temporary beside it, pipeline/output_files.hpp) into `file`: false after
// saying why on stderr.
bool stage(const std::filesystem::path& path, StagedFile* file) {
  std::string error;
  if (file->create(path.string(), &error)) return true;
  std::cerr << "synth: " << error << "\n";
  return false;
}

}  // namespace

std::map<long, Pose> read_ground_truth(const std::string& path) {
  std::map<long, Pose> truth;
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);  // the header
  while (std::getline(f, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream in(line);
    long frame;
    double t, r[3], p[3];
    if (!(in >> frame >> t >> r[0] >> r[1] >> r[2] >> p[0] >> p[1] >> p[2])) continue;
    truth[frame] = Pose(rotation_from_rodrigues({r[0], r[1], r[2]}), Vec3(p[0], p[1], p[2]));
  }
  return truth;
}

// Every output is written to a temporary beside its final name (StagedFile: the naming, and
// the removal of a dead run's temporaries, are overlay's) and all are renamed together once
// the clip is complete: a run stopped by a signal, or one that fails, leaves no partial clip.
int run_synth(const SynthOptions& o) {
  namespace fs = std::filesystem;
  if (!synth_options_ok(o)) return kExitBadInput;
  std::mt19937 rng(o.seed);
  const fs::path dir(o.out_dir);

  // Plane texture with the 2x2 board (white margin around each tag comes from its border).
  const std::optional<cv::Mat> board = board_plane(rng);
  if (!board) return kExitFailure;
  if (const int code = synth_stopped(o, -1)) return code;

  StagedFile video, truth, calib_file, scene, texture;
  const auto cannot_write = [&](const fs::path& path) {
    std::cerr << "synth: " << path.string() << ": cannot write (disk full?)\n";
    return kExitFailure;
  };
  if (!stage(dir / "texture.png", &texture)) return kExitFailure;
  if (!cv::imwrite(texture.temp(), face_texture())) return cannot_write(dir / "texture.png");
  const detect::Calibration calib = synth_calibration(o);
  std::string error;
  if (!stage(dir / "calib.yml", &calib_file)) return kExitFailure;
  if (!detect::save_calibration(calib_file.temp(), calib, &error))
    return cannot_write(dir / "calib.yml");
  if (!stage(dir / "scene.json", &scene)) return kExitFailure;
  if (!write_text_checked(scene.temp(), scene_json())) return cannot_write(dir / "scene.json");
  cv::Mat distort_x, distort_y;
  distortion_maps(o, calib, distort_x, distort_y);
  if (const int code = synth_stopped(o, -1)) return code;

  const std::string video_path = (dir / "sample.mp4").string();
  if (!stage(video_path, &video)) return kExitFailure;
  const int fourcc = cv::VideoWriter::fourcc(o.codec[0], o.codec[1], o.codec[2], o.codec[3]);
  // The temporary keeps the extension: the writer picks its container from it.
  cv::VideoWriter writer(video.temp(), cv::CAP_FFMPEG, fourcc, o.fps, cv::Size(o.width, o.height));
  if (!writer.isOpened()) {
    std::cerr << video_path << ": cannot open for writing with codec " << o.codec << "\n";
    return kExitFailure;
  }
  if (!stage(dir / "ground_truth.csv", &truth)) return kExitFailure;
  std::ofstream truth_out(truth.temp(), std::ios::binary | std::ios::trunc);
  truth_out << "frame,time_s,rx,ry,rz,tx,ty,tz\n";

  FrameMaker maker(o, *board, calib, distort_x, distort_y);
  const int frames = static_cast<int>(std::lround(o.seconds * o.fps));
  std::vector<StagedFile> pngs;  // --png-dir's frames, staged like the rest
  for (int f = 0; f < frames; ++f) {
    if (const int code = synth_stopped(o, f)) return code;
    const double t = f / o.fps;
    const Pose cam_from_board = camera_at(o, t);
    const cv::Mat& frame = maker.frame(cam_from_board, rng);
    writer.write(frame);
    if (!o.png_dir.empty()) {
      char name[64];
      std::snprintf(name, sizeof name, "%04d.png", f);
      pngs.emplace_back();
      if (!stage(fs::path(o.png_dir) / name, &pngs.back())) return kExitFailure;
      if (!cv::imwrite(pngs.back().temp(), frame)) return cannot_write(fs::path(o.png_dir) / name);
    }
    truth_out << truth_row(f, t, cam_from_board);
  }
  writer.release();
  truth_out.close();
  if (!truth_out) return cannot_write(dir / "ground_truth.csv");
  // The last check: a signal after it comes too late, the outputs are complete.
  if (const int code = synth_stopped(o, frames)) return code;
  std::vector<StagedFile*> commit = {&video, &truth, &calib_file, &scene, &texture};
  for (StagedFile& png : pngs) commit.push_back(&png);
  if (!commit_all(commit, &error)) {
    std::cerr << "synth: " << error << "\n";
    return kExitFailure;
  }
  std::cerr << "synth: wrote " << frames << " frames to " << video_path << "\n";
  return kExitOk;
}

int run_synth_command(SynthCommand& c) {
  c.options.stop_signal = stop_signal();  // SIGINT / SIGTERM: stopped at the next frame
  return run_synth(c.options);
}

void add_synth_command(CLI::App& app, SynthCommand* c) {
  CLI::App* synth = c->sub = app.add_subcommand(
      "synth", "Make the bundled sample: a tag board clip with ground truth, calib and scene");
  synth->add_option("--out-dir", c->options.out_dir, "output folder")->capture_default_str();
  synth->add_option("--seconds", c->options.seconds, "clip length")->capture_default_str();
  synth->add_option("--fps", c->options.fps, "frame rate")->capture_default_str();
  synth->add_option("--seed", c->options.seed, "noise seed")->capture_default_str();
  synth->add_option("--codec", c->options.codec, "fourcc (mp4v, avc1, MJPG)")
      ->capture_default_str();
  synth->add_option("--png-dir", c->options.png_dir, "also write each frame as PNG here");
  synth->add_option("--width", c->options.width, "frame width")->capture_default_str();
  synth->add_option("--height", c->options.height, "frame height")->capture_default_str();
  synth->add_option("--focal", c->options.focal, "focal length, px (0: 600 x width / 640)")
      ->capture_default_str();
  synth->add_option("--k1", c->options.k1, "radial distortion k1")->capture_default_str();
  synth->add_option("--k2", c->options.k2, "radial distortion k2")->capture_default_str();
  synth->add_option("--shake", c->options.shake_deg, "hand-held shake of the aim, degrees")
      ->capture_default_str();
  synth->add_option("--distance-scale", c->options.distance_scale,
                    "the camera's distance from the board, scaled")
      ->capture_default_str();
}

}  // namespace artrack::app
