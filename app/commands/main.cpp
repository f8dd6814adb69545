// artrack: augmented-reality tracking for recorded video. Subcommands:
//   solve   batches of pose problems in JSON (docs/DESIGN.md contract)
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <tuple>
#include <iostream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "artrack/detect/input_file.hpp"
#include "pipeline/did_you_mean.hpp"
#include "pipeline/overlay.hpp"
#include "commands/regress_command.hpp"
#include "commands/solve_command.hpp"
#include "commands/synth_command.hpp"

namespace {

// SIGINT / SIGTERM during `overlay`: the run stops at the next frame and cleans up (a second
// signal is not caught: it ends the process at once).
std::atomic<int> g_stop_signal{0};

extern "C" void on_stop_signal(int sig) {
  g_stop_signal.store(sig);
  std::signal(sig, SIG_DFL);
}

// The long option names `sub` takes, with their dashes ("--video").
std::vector<std::string> long_options(const CLI::App& sub) {
  std::vector<std::string> names = {"--help"};
  for (const CLI::Option* opt : sub.get_options())
    for (const std::string& n : opt->get_lnames()) names.push_back("--" + n);
  return names;
}

// What CLI11 says of an argument it did not expect ("The following arguments were not
// expected: --vidoe x.mp4"), said about the first such argument, with the option it most
// likely stands for; "" when every argument is known.
std::string unknown_argument(CLI::App& app, int argc, char** argv) {
  if (argc < 2) return "";
  const std::string command = argv[1];
  const CLI::App* sub = nullptr;
  for (const CLI::App* s : app.get_subcommands([](CLI::App*) { return true; }))
    if (s->get_name() == command) sub = s;
  if (!sub) return "";
  const std::vector<std::string> known = long_options(*sub);
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0 || arg == "--") continue;
    const std::string name = arg.substr(0, arg.find('='));
    if (std::find(known.begin(), known.end(), name) != known.end()) continue;
    return command + ": unknown option " + name +
           artrack::app::did_you_mean(name, known) + " (artrack " + command + " --help lists " +
           "them)";
  }
  return "";
}

// Where `overlay`'s outputs go. --out-dir DIR: every output in DIR (an output named relative
// is taken inside DIR, so `--out-dir run1 --tum traj.txt` is run1/traj.txt); otherwise the
// pose log and timing report beside --out when only --out is named (as Python's overlay()
// does: `--out run1/o.mp4` wrote them into ./out/, over an earlier run's); else out/.
void place_outputs(const CLI::App& overlay, const std::string& out_dir,
                   artrack::app::OverlayOptions& o) {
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
std::string check_overlay_inputs(const CLI::App& overlay, const artrack::app::OverlayOptions& o) {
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

int main(int argc, char** argv) try {
  // `overlay` catches SIGINT / SIGTERM from the start, before its options are parsed: a signal
  // while it starts or reads its inputs stops it cleanly there (130 / 143) rather than killing
  // it or being noticed only once the frames begin.
  if (argc > 1 && std::string(argv[1]) == "overlay") {
    struct sigaction action {};
    action.sa_handler = on_stop_signal;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, nullptr);
    sigaction(SIGTERM, &action, nullptr);
  }
  CLI::App app{"artrack " ARTRACK_VERSION ": AR tracking pipeline for recorded video"};
  const std::vector<std::string> commands = {"overlay", "solve", "synth", "regress"};
  // A mistyped command: CLI11 says only "A subcommand is required".
  if (argc > 1 && argv[1][0] != '-' &&
      std::find(commands.begin(), commands.end(), argv[1]) == commands.end()) {
    std::cerr << "artrack: unknown command " << argv[1]
              << artrack::app::did_you_mean(argv[1], commands)
              << " (commands: overlay, solve, synth, regress; artrack --help)\n";
    return artrack::app::kExitBadInput;
  }
  app.require_subcommand(1);
  app.set_version_flag("--version", ARTRACK_VERSION);

  std::string solve_input = "-";
  CLI::App* solve = app.add_subcommand(
      "solve", "Solve pose problems given as JSON (file or '-' for stdin); results on stdout");
  solve->add_option("--input,-i", solve_input, "input JSON file, or - for stdin")
      ->capture_default_str();

  artrack::app::OverlayOptions overlay_options;
  std::string frames_range;
  CLI::App* overlay = app.add_subcommand(
      "overlay",
      "Track the scene's targets in a video and composite its virtual objects onto every frame "
      "(no input named: the bundled sample; otherwise --video, --calib and --scene or --tag-size)");
  overlay->add_option("--video", overlay_options.video,
                      "video file, image, image sequence (frames/%04d.png) or folder of images");
  overlay->add_option("--calib", overlay_options.calib,
                      "OpenCV calibration YAML/XML (camera_matrix, distortion_coefficients, "
                      "image_width, image_height)");
  overlay->add_option("--scene", overlay_options.scene, "scene JSON (targets and virtual objects)");
  overlay
      ->add_option("--tag-size", overlay_options.tag_size,
                   "instead of --scene: every tag of --family is its own target (family/ID), "
                   "each S wide (its black square), a cube drawn on each")
      ->check(CLI::PositiveNumber);
  std::string out_dir;
  overlay->add_option("--out-dir", out_dir,
                      "every output in this folder (overlay.mp4, poses.csv, timing.json; "
                      "outputs named relative go inside it)");
  overlay->add_option("--out", overlay_options.out,
                      "output video (default out/overlay.mp4; poses.csv and timing.json go "
                      "beside it unless named)");
  overlay->add_option("--poses", overlay_options.poses, "pose log CSV")->capture_default_str();
  overlay->add_option("--timing", overlay_options.timing, "frame-timing JSON")
      ->capture_default_str();
  bool no_video = false;
  overlay->add_flag("--no-video", no_video,
                    "poses and timing only: nothing is rendered or encoded (no --out)");
  overlay->add_option("--tum", overlay_options.tum,
                      "also write the camera trajectory in the TUM format (timestamp tx ty tz "
                      "qx qy qz qw), one file per target when the scene has several");
  overlay->add_option("--frames", frames_range, "decoded-frame range START:END (END exclusive)");
  overlay->add_option("--codec", overlay_options.codec, "output fourcc: mp4v, avc1 (H.264), MJPG")
      ->capture_default_str();
  overlay
      ->add_option("--assumed-noise-px", overlay_options.assumed_noise_px,
                   "image noise (px) for NPL's predicted error per point target (poses.csv "
                   "predicted_error; 0: off)")
      ->check(CLI::NonNegativeNumber);
  overlay->add_flag("--smooth", overlay_options.smooth,
                    "filter tag and chessboard poses over time (drawn smoothed; poses.csv adds "
                    "smooth_* columns)");
  overlay
      ->add_option("--smooth-lag", overlay_options.smooth_lag,
                   "with --smooth: frames looked ahead (each pose smoothed with the frames up to "
                   "N after it; 0: from the frames before it only)")
      ->capture_default_str();
  overlay->add_flag("--covariance", overlay_options.covariance,
                    "poses.csv adds each pose's 6x6 covariance (cov_* columns)");
  overlay->add_flag("--draw-evidence", overlay_options.draw_evidence,
                    "mark the image edge points each edge-tracked pose rests on (blue dots)");
  auto& det = overlay_options.detector;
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
  overlay->add_flag("!--no-guided-detection", overlay_options.guide.enabled,
                    "scan every frame whole for tags (default: around the last frames' tags, "
                    "the whole frame every --full-scan-every frames)");
  overlay
      ->add_option("--full-scan-every", overlay_options.guide.full_scan_every,
                   "guided detection scans the whole frame every K frames (1..1000)")
      ->capture_default_str();
  overlay->add_flag("!--no-progress", overlay_options.progress, "no progress line on stderr");
  overlay
      ->add_option("--progress-every", overlay_options.progress_every_s,
                   "when stderr is not a terminal: a progress line every S seconds (0: every "
                   "frame)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 86400.0));
  overlay
      ->add_option("--gl-backend", overlay_options.gl_backend,
                   "offscreen GL: osmesa, or egl (surfaceless)")
      ->capture_default_str();
  overlay->add_flag("!--sequential", overlay_options.pipelined,
                    "run every stage on one thread (no pipelining)");

  artrack::app::RegressOptions regress_options;
  CLI::App* regress = app.add_subcommand(
      "regress", "Re-run the pipeline headless on the golden frames and compare (data/golden)");
  regress->add_option("--manifest", regress_options.manifest, "golden manifest JSON");
  regress->add_option("--out-dir", regress_options.out_dir, "diff images and summary")
      ->capture_default_str();
  regress->add_flag("--update", regress_options.update, "rewrite the golden files");
  regress->add_option("--gl-backend", regress_options.gl_backend, "osmesa or egl")
      ->capture_default_str();

  artrack::app::SynthOptions synth_options;
  CLI::App* synth = app.add_subcommand(
      "synth", "Make the bundled sample: a tag board clip with ground truth, calib and scene");
  synth->add_option("--out-dir", synth_options.out_dir, "output folder")->capture_default_str();
  synth->add_option("--seconds", synth_options.seconds, "clip length")->capture_default_str();
  synth->add_option("--fps", synth_options.fps, "frame rate")->capture_default_str();
  synth->add_option("--seed", synth_options.seed, "noise seed")->capture_default_str();
  synth->add_option("--codec", synth_options.codec, "fourcc (mp4v, avc1, MJPG)")
      ->capture_default_str();
  synth->add_option("--png-dir", synth_options.png_dir, "also write each frame as PNG here");
  synth->add_option("--width", synth_options.width, "frame width")->capture_default_str();
  synth->add_option("--height", synth_options.height, "frame height")->capture_default_str();
  synth->add_option("--focal", synth_options.focal, "focal length, px (0: 600 x width / 640)")
      ->capture_default_str();
  synth->add_option("--k1", synth_options.k1, "radial distortion k1")->capture_default_str();
  synth->add_option("--k2", synth_options.k2, "radial distortion k2")->capture_default_str();
  synth->add_option("--shake", synth_options.shake_deg, "hand-held shake of the aim, degrees")
      ->capture_default_str();
  synth->add_option("--distance-scale", synth_options.distance_scale,
                    "the camera's distance from the board, scaled")
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ExtrasError& e) {
    const std::string message = unknown_argument(app, argc, argv);
    if (message.empty()) return app.exit(e) == 0 ? 0 : artrack::app::kExitBadInput;
    std::cerr << message << "\n";
    return artrack::app::kExitBadInput;
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : artrack::app::kExitBadInput;
  }

  if (solve->parsed()) {
    // The input is capped (/dev/urandom reached 4 GB in 16 s) and is a regular file or stdin:
    // a device or a FIFO by name is refused, never read.
    constexpr size_t kMaxSolveInputBytes = size_t{256} << 20;
    std::string text, why;
    if (solve_input == "-") {
      std::vector<char> buffer(1 << 16);
      while (std::cin.read(buffer.data(), static_cast<std::streamsize>(buffer.size())) ||
             std::cin.gcount() > 0) {
        const size_t n = static_cast<size_t>(std::cin.gcount());
        // Grown by doubling, but never past the cap and one buffer: a string's own doubling
        // held 512 MB for 300 MB of input.
        if (text.size() + n > text.capacity())
          text.reserve(std::min(std::max(2 * text.capacity(), text.size() + n),
                                kMaxSolveInputBytes + buffer.size()));
        text.append(buffer.data(), n);
        if (text.size() > kMaxSolveInputBytes) {
          std::cerr << "standard input (-): larger than 256 MB; refused\n";
          return artrack::app::kExitBadInput;
        }
      }
    } else if (!artrack::detect::read_regular_file(solve_input, kMaxSolveInputBytes, &text,
                                                   &why)) {
      std::cerr << solve_input << ": " << why << "\n";
      return artrack::app::kExitBadInput;
    }
    return artrack::app::run_solve(text, solve_input, std::cout, std::cerr);
  }
  if (synth->parsed()) return artrack::app::run_synth(synth_options);
  if (regress->parsed()) return artrack::app::run_regress(regress_options);
  if (overlay->parsed()) {
    std::string error;
    if (!frames_range.empty() &&
        !artrack::app::parse_frame_range(frames_range, &overlay_options.first_frame,
                                         &overlay_options.last_frame, &error)) {
      std::cerr << error << "\n";
      return artrack::app::kExitBadInput;
    }
    if (const std::string m = check_overlay_inputs(*overlay, overlay_options); !m.empty()) {
      std::cerr << m << "\n";
      return artrack::app::kExitBadInput;
    }
    if (no_video && overlay->count("--out") > 0) {
      std::cerr << "overlay: --no-video writes no video: drop --out " << overlay_options.out
                << " or --no-video\n";
      return artrack::app::kExitBadInput;
    }
    overlay_options.write_video = !no_video;
    place_outputs(*overlay, out_dir, overlay_options);
    overlay_options.stop_signal = &g_stop_signal;
    return artrack::app::run_overlay(overlay_options);
  }
  return artrack::app::kExitBadInput;
} catch (const std::exception& e) {
  // Every known bad input is reported where it is read; this is the net for what is not.
  std::cerr << "artrack: internal error: " << e.what() << "\n";
  return artrack::app::kExitFailure;
}
