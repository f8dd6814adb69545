// `artrack overlay`: the main job. Recorded video in; detection, correspondence, pose and OI
// refinement per target; OSMesa rendering of the scene's virtual objects composited onto every
// frame; a video, a pose log (CSV) and a frame-timing report (JSON) out.
//
// The same entry point serves the CLI and the Python module (app/python): messages go to
// `log`, a caller may follow (and cancel) the run frame by frame, and may take the per-frame
// poses and the timing report in memory besides the files.
#pragma once

#include <atomic>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/tag_guide.hpp"
#include "artrack/render/gl_context.hpp"
#include "artrack/track/tracking.hpp"
#include "pipeline/exit_codes.hpp"
#include "pipeline/reports.hpp"

namespace artrack::app {

// What a finished run hands back in memory (filled only when the outputs were written).
struct OverlayReport {
  std::vector<PoseRow> rows;
  std::string timing_json;              // the text of timing.json
  std::vector<std::string> tum_files;   // the TUM trajectories written, if asked for
};

struct OverlayOptions {
  // Empty: the bundled sample in data_dir/sample (the CLI asks for all three, or none: it never
  // mixes a user's video with the sample's calibration or scene).
  std::string video, calib, scene;
  // The bundled data, as the caller found it from its own place (data_dir.hpp: the CLI from
  // its executable, Python from its module); empty: the source tree's (tests, benchmarks).
  std::string data_dir;
  // > 0 with no scene: every tag of detector.family is its own target (named `family/ID`),
  // each taken to be this wide (the black square, in the calibration's unit of choice), with a
  // box drawn on it: `--tag-size`, a first run that needs no scene file.
  double tag_size = 0;
  // False: no video is rendered or encoded (`--no-video`); `out` is not written, and the pose
  // log and the timing report are.
  bool write_video = true;
  std::string out = "out/overlay.mp4";
  std::string poses = "out/poses.csv";
  std::string timing = "out/timing.json";
  // Non-empty: the camera trajectory in the TUM format (see tum_paths), one file per target.
  std::string tum;
  long first_frame = 0;  // decoded-frame index range [first, last); last < 0: to the end
  long last_frame = -1;
  std::string codec = "mp4v";
  detect::AprilTagOptions detector;
  // Tag detection around the last frames' tags, the whole frame every K frames and whenever an
  // expected tag is missing (detect/tag_guide.hpp); enabled = false scans every frame whole.
  detect::TagGuideOptions guide;
  bool progress = true;
  // When stderr is not a terminal, a progress line every this many seconds (0: every frame);
  // on a terminal one line rewritten in place, a few times a second.
  double progress_every_s = 5;
  bool pipelined = true;  // false: every stage on one thread, one frame at a time
  // Frames each queue between the stages holds; 0: by the frame's size, about 32 MB a queue
  // (16 frames at 640x480, 12 at 1280x720, 5 at 1920x1080; 4 at least): more frames queued let
  // decoding and detection run ahead while the draw thread starts (its GL context and the
  // distortion maps) and absorb one stage's hiccups (BENCHMARKS.md, "Queue capacity").
  int queue_capacity = 0;
  render::GlBackend gl_backend = render::GlBackend::osmesa;  // or egl (surfaceless)
  // > 0: each point target's row carries NPL's predicted error at this image noise (pixels,
  // Ansar & Daniilidis 2003 sec. 3.2, lambda = 2), the bound on |x_e| / |x| of the linear solution.
  double assumed_noise_px = 0;
  bool draw_evidence = false;  // mark the edge points each edge-tracked pose rests on
  // Filter point targets' poses over time (track/pose_filter.hpp): drawn with the filtered
  // pose; poses.csv keeps the measured one and adds the filtered one in `smooth_*` columns.
  bool smooth = false;
  // poses.csv adds the pose's covariance (`cov_*` columns, docs/REFERENCE.md).
  bool covariance = false;
  // With smooth: frames looked ahead (fixed-lag smoothing: frame f's pose from frames up to
  // f + smooth_lag; each frame is drawn that many frames late); 0: the causal filter alone.
  int smooth_lag = 3;

  // Messages (errors, the progress line, the closing line); null: std::cerr.
  std::ostream* log = nullptr;
  // Called on the calling thread after each frame is written, with the frames written so far
  // and the expected total (-1 when the source cannot tell). Returning false cancels the run:
  // the partial outputs are removed and run_overlay returns kExitCancelled.
  std::function<bool(long written, long expected)> on_frame;
  OverlayReport* report = nullptr;  // filled on success (and on "no target seen")
  // Set (to the signal's number) by a signal handler: the run stops at the next frame, removes
  // its temporaries, keeps any earlier outputs and returns 128 + the signal.
  const std::atomic<int>* stop_signal = nullptr;

  // The options alone in range, before any file is read: the reason names the CLI flag
  // ("--smooth-lag: must be 0..30 frames"); run_overlay refuses them with it (exit 2).
  bool is_valid(std::string* why = nullptr) const;
};


int run_overlay(const OverlayOptions& options);

// "START:END" (either may be empty, END exclusive) into the options' frame range; false and a
// message for anything else.
bool parse_frame_range(const std::string& text, long* first, long* last, std::string* error);

// The TUM file for each target: `path` itself when the scene has a single target of a fixed
// name; otherwise `<stem>_<target><ext>` beside it, with any character of the target's name
// other than letters, digits, '-', '_' and '.' replaced by '-' (tag_family targets are named
// `family/ID`: traj.txt -> traj_loose-7.txt).
std::string tum_path(const std::string& path, const std::string& target, bool single_target);

}  // namespace artrack::app
