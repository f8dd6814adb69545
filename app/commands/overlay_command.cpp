#include "commands/overlay_command.hpp"

#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>
#include <string>
#include <tuple>
#include <vector>

#include "pipeline/data_dir.hpp"
#include "pipeline/exit_codes.hpp"
#include "pipeline/stop_signals.hpp"

namespace artrack::app {

namespace {

// Where `overlay`'s outputs go. --out-dir DIR: every output in DIR (an output named relative
// is taken inside DIR, so `--out-dir run1 --tum traj.txt` is run1/traj.txt); otherwise the
// pose log and timing report beside --out when only --out is named (as Python's overlay()
// does: `--out run1/o.mp4` wrote them into ./out/, over an earlier run's); else out/.
void place_outputs(const CLI::App& overlay, const std::string& out_dir, OverlayOptions& o) {
  namespace fs = std::filesystem;
  const bool out = overlay.count("--out") > 0, poses = overlay.count("--poses") > 0,
             timing = overlay.count("--timing") > 0;
  if (!out_dir.empty()) {
    const auto inside = [&](std::string& path, bool given, const char* name) {
      if (!given)
        path = (fs::path(out_dir) / name).string();
      else if (!path.empty() && fs::path(path).is_relative())
        path = (fs::path(out_dir) / path).string();
    };
    inside(o.out, out, "overlay.mp4");
    inside(o.poses, poses, "poses.csv");
    inside(o.timing, timing, "timing.json");
    if (!o.tum.empty() && fs::path(o.tum).is_relative()) o.tum = (fs::path(out_dir) / o.tum).string();
    return;
  }
  if (out) {
    const fs::path folder = fs::path(o.out).parent_path();
    if (!poses) o.poses = (folder / "poses.csv").string();
    if (!timing) o.timing = (folder / "timing.json").string();
  }
}

// `overlay`'s inputs: all of them, or none (the bundled sample). A missing one is never filled
// from the sample: a run without --scene used the sample's 5 cm board on a user's 10 cm tag
// and reported poses at half the distance, with exit 0. Returns "" or the message.
std::string check_overlay_inputs(const CLI::App& overlay, const OverlayOptions& o) {
  const bool video = overlay.count("--video") > 0, calib = overlay.count("--calib") > 0,
             scene = overlay.count("--scene") > 0, tag_size = overlay.count("--tag-size") > 0;
  if (!video && !calib && !scene && !tag_size) return "";  // the bundled sample
  std::vector<std::string> missing;
  if (!video) missing.push_back("--video FILE");
  if (!calib) missing.push_back("--calib FILE");
  if (!scene && !tag_size) missing.push_back("--scene FILE (or --tag-size S)");
  if (missing.empty()) {
    for (const auto& [given, name, value] :
         {std::tuple{video, "--video", &o.video}, {calib, "--calib", &o.calib},
          {scene, "--scene", &o.scene}})
      if (given && value->empty()) return std::string("overlay: ") + name + ": is empty";
    return "";
  }
  std::string m = "overlay: missing ";
  for (size_t i = 0; i < missing.size(); ++i)
    m += (i == 0 ? "" : i + 1 == missing.size() ? " and " : ", ") + missing[i];
  return m + " (an input was named, so none is taken from the bundled sample; `artrack overlay` "
             "with no input runs the sample)";
}

}  // namespace

void add_overlay_command(CLI::App& app, OverlayCommand* c) {
  OverlayOptions& o = c->options;
  CLI::App* overlay = c->sub = app.add_subcommand(
      "overlay",
      "Track the scene's targets in a video and composite its virtual objects onto every frame "
      "(no input named: the bundled sample; otherwise --video, --calib and --scene or --tag-size)");
  overlay->add_option("--video", o.video,
                      "video file, image, image sequence (frames/%04d.png) or folder of images");
  overlay->add_option("--calib", o.calib,
                      "OpenCV calibration YAML/XML (camera_matrix, distortion_coefficients, "
                      "image_width, image_height)");
  overlay->add_option("--scene", o.scene, "scene JSON (targets and virtual objects)");
  overlay
      ->add_option("--tag-size", o.tag_size,
                   "instead of --scene: every tag of --family is its own target (family/ID), "
                   "each S wide (its black square), a cube drawn on each")
      ->check(CLI::PositiveNumber);
  overlay->add_option("--out-dir", c->out_dir,
                      "every output in this folder (overlay.mp4, poses.csv, timing.json; "
                      "outputs named relative go inside it)");
  overlay->add_option("--out", o.out,
                      "output video (default out/overlay.mp4; poses.csv and timing.json go "
                      "beside it unless named)");
  overlay->add_option("--poses", o.poses, "pose log CSV")->capture_default_str();
  overlay->add_option("--timing", o.timing, "frame-timing JSON")
      ->capture_default_str();
  overlay->add_flag("--no-video", c->no_video,
                    "poses and timing only: nothing is rendered or encoded (no --out)");
  overlay->add_option("--tum", o.tum,
                      "also write the camera trajectory in the TUM format (timestamp tx ty tz "
                      "qx qy qz qw), one file per target when the scene has several");
  overlay->add_option("--frames", c->frames_range, "decoded-frame range START:END (END exclusive)");
  overlay->add_option("--codec", o.codec, "output fourcc: mp4v, avc1 (H.264), MJPG")
      ->capture_default_str();
  overlay
      ->add_option("--assumed-noise-px", o.assumed_noise_px,
                   "image noise (px) for NPL's predicted error per point target (poses.csv "
                   "predicted_error; 0: off)")
      ->check(CLI::NonNegativeNumber);
  overlay->add_flag("--smooth", o.smooth,
                    "filter tag and chessboard poses over time (drawn smoothed; poses.csv adds "
                    "smooth_* columns)");
  overlay
      ->add_option("--smooth-lag", o.smooth_lag,
                   "with --smooth: frames looked ahead (each pose smoothed with the frames up to "
                   "N after it; 0: from the frames before it only)")
      ->capture_default_str();
  overlay->add_flag("--covariance", o.covariance,
                    "poses.csv adds each pose's 6x6 covariance (cov_* columns)");
  overlay->add_flag("--draw-evidence", o.draw_evidence,
                    "mark the image edge points each edge-tracked pose rests on (blue dots)");
  auto& det = o.detector;
  overlay->add_option("--family", det.family, "AprilTag family")->capture_default_str();
  overlay
      ->add_option("--quad-decimate", det.quad_decimate,
                   "quad detection on an image decimated by this (2: ~4x faster)")
      ->capture_default_str();
  overlay->add_option("--quad-sigma", det.quad_sigma, "blur before segmentation (noisy images)")
      ->capture_default_str();
  overlay->add_option("--detector-threads", det.nthreads, "libapriltag worker threads")
      ->capture_default_str();
  overlay->add_option("--refine-edges", det.refine_edges, "snap quad edges to gradients")
      ->capture_default_str();
  overlay->add_option("--decode-sharpening", det.decode_sharpening, "payload sharpening")
      ->capture_default_str();
  overlay->add_option("--max-hamming", det.max_hamming, "corrected bits accepted (0-2)")
      ->capture_default_str();
  overlay
      ->add_option("--refine-corners", det.refine_corners, "re-fit tag corners on the full image")
      ->capture_default_str();
  overlay->add_flag("!--no-guided-detection", o.guide.enabled,
                    "scan every frame whole for tags (default: around the last frames' tags, "
                    "the whole frame every --full-scan-every frames)");
  overlay
      ->add_option("--full-scan-every", o.guide.full_scan_every,
                   "guided detection scans the whole frame every K frames (1..1000)")
      ->capture_default_str();
  overlay->add_flag("!--no-progress", o.progress, "no progress line on stderr");
  overlay
      ->add_option("--progress-every", o.progress_every_s,
                   "when stderr is not a terminal: a progress line every S seconds (0: every "
                   "frame)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 86400.0));
  overlay
      ->add_option("--gl-backend", c->gl_backend,
                   "offscreen GL: osmesa, or egl (surfaceless)")
      ->capture_default_str();
  overlay->add_flag("!--sequential", o.pipelined,
                    "run every stage on one thread (no pipelining)");
}

int run_overlay_command(OverlayCommand& c) {
  OverlayOptions& o = c.options;
  std::string error;
  if (!c.frames_range.empty() &&
      !parse_frame_range(c.frames_range, &o.first_frame, &o.last_frame, &error)) {
    std::cerr << error << "\n";
    return kExitBadInput;
  }
  if (const auto backend = render::gl_backend_from_string(c.gl_backend)) {
    o.gl_backend = *backend;
  } else {
    std::cerr << "--gl-backend: must be osmesa or egl\n";
    return kExitBadInput;
  }
  if (const std::string m = check_overlay_inputs(*c.sub, o); !m.empty()) {
    std::cerr << m << "\n";
    return kExitBadInput;
  }
  if (c.no_video && c.sub->count("--out") > 0) {
    std::cerr << "overlay: --no-video writes no video: drop --out " << o.out << " or --no-video\n";
    return kExitBadInput;
  }
  o.write_video = !c.no_video;
  place_outputs(*c.sub, c.out_dir, o);
  o.stop_signal = stop_signal();  // SIGINT / SIGTERM: stopped at the next frame, cleanly
  o.data_dir = find_data_dir(executable_path(), ARTRACK_DATA_FROM_BINARY);
  return run_overlay(o);
}

}  // namespace artrack::app
