// The parts run_overlay is composed of, in the order it runs them (overlay.cpp), each testable
// alone: the options checked, the inputs opened, the outputs staged, every frame handed to the
// sink by the stages' runner (runner.hpp), and the outputs written and renamed into place.
// Each part returns 0 or the exit code, with its message written to `err`.
#pragma once

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <opencv2/videoio.hpp>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "artrack/detect/calibration.hpp"
#include "artrack/detect/video_source.hpp"
#include "pipeline/output_files.hpp"
#include "pipeline/overlay.hpp"
#include "pipeline/reports.hpp"
#include "pipeline/scene.hpp"
#include "pipeline/stages.hpp"

namespace artrack::app {

// 1. The options alone, before any file is read or written.
int check_options(const OverlayOptions& o, std::ostream& err);

// 2. The inputs: calibration, scene, detectors, the video and its first decodable frame.
struct Inputs {
  std::optional<detect::Calibration> calib;
  std::optional<Scene> scene;
  std::vector<std::unique_ptr<detect::AprilTagDetector>> detectors;  // one per detect worker
  std::unique_ptr<detect::VideoSource> source;
  cv::Mat first;
  std::vector<std::pair<long, std::string>> undecodable_before;  // frames before `first`
};

// `loaded`, if given, is called once the calibration and the scene are loaded and checked,
// before the detectors, the video and its first frame (run_overlay starts the renderer there).
int open_inputs(const OverlayOptions& o, std::ostream& err, Inputs* in,
                const std::function<void()>& loaded = {});

// 3. The outputs: exclusive temporaries beside the final names, renamed into place at the end
// (output_files.hpp); destroyed, they remove themselves.
struct Outputs {
  StagedFile video, poses, timing;
  cv::VideoWriter writer;
  std::ofstream pose_log;
};

int open_outputs(const OverlayOptions& o, double fps, cv::Size size, std::ostream& err,
                 Outputs* out);

// 4. The encoding end: each frame, in order, into the video, the pose log, the reports, the
// progress line and the caller's callback.
class FrameSink {
 public:
  FrameSink(const OverlayOptions& o, Outputs& out, long expected, long hint, std::ostream& err)
      : o_(o), out_(out), expected_(expected), hint_(hint), err_(err), tty_(isatty(2) != 0) {}

  void operator()(FrameRecord& w) {
    if (w.corrupt) {
      err_ << w.corrupt_name << ": " << w.corrupt_reason << "; skipped\n";
      timing.add_skipped(w);
      return;
    }
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_ms();
    if (o_.write_video) out_.writer.write(w.frame);
    const auto t1 = Clock::now();
    w.times.encode = ms_between(t0, t1);
    w.cpu.encode = thread_cpu_ms() - c0;
    bool any = false;
    for (const track::TargetResult& t : w.targets) {
      out_.pose_log << PoseLog::row(w.index, w.time_s, t, o_.smooth, o_.covariance);
      any = any || t.ok();
      if (o_.report) o_.report->rows.push_back(PoseLog::pose_row(w.index, w.time_s, t));
    }
    timing.add_rows(w.index, w.targets);
    if (!o_.tum.empty()) tum.add(w.time_s, w.targets);
    seen_frames += any;
    for (int id : w.tag_ids) ++tag_frames[id];
    timing.add_frame(w, ms_between(w.started, t1));
    ++written;
    progress();
    if (o_.on_frame && !cancelled && !o_.on_frame(written, expected_)) cancelled = true;
  }

  // What the run ended on: 0, or a signal's or the caller's stop (nothing is kept then).
  int stopped() const {
    const int sig = o_.stop_signal ? o_.stop_signal->load() : 0;
    if (sig != 0) {
      err_ << (o_.progress && tty_ ? "\n" : "") << "overlay: stopped by "
           << (sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "a signal") << " after "
           << written << " frames; no output written\n";
      return 128 + sig;
    }
    if (cancelled) {
      err_ << (o_.progress && tty_ ? "\n" : "") << "overlay: cancelled after " << written
           << " frames; no output written\n";
      return kExitCancelled;
    }
    return 0;
  }
  bool stop_requested() const {
    return cancelled || (o_.stop_signal && o_.stop_signal->load() != 0);
  }
  bool tty() const { return tty_; }
  // On a terminal, the progress line brought to the last frame and ended.
  void end_progress() {
    if (!o_.progress || !tty_) return;
    if (written > 0) progress_line(Clock::now());
    err_ << "\n";
  }

  TimingReport timing;
  TumLog tum;
  long written = 0, seen_frames = 0;
  // Frames in which each tag id was found (a target's tag or not): what "no target seen" says.
  // Counted once per detection, so a tag found twice in a frame counts twice (never seen so).
  std::map<int, long> tag_frames;
  std::atomic<bool> cancelled{false};
  const Clock::time_point run_start = Clock::now();

 private:
  // `frame 174/300 (58 %) 173 fps ~1 s`: rewritten in place on a terminal (the first frame,
  // then every quarter second); otherwise a line for the first frame and then one every
  // progress_every_s, so that a log shows the run is alive without a line per frame.
  void progress() {
    if (!o_.progress) return;
    const auto now = Clock::now();
    const double since_ms = ms_between(last_progress_, now);
    if (written > 1 && since_ms < (tty_ ? 250 : 1000 * o_.progress_every_s)) return;
    progress_line(now);
  }
  void progress_line(Clock::time_point now) {
    last_progress_ = now;
    const double elapsed = ms_between(run_start, now) / 1000;
    const double rate = static_cast<double>(written) / std::max(elapsed, 1e-9);
    std::string line = "frame " + std::to_string(written);
    if (expected_ > 0) {
      const long total = std::max(expected_, written);
      line += "/" + std::to_string(total) + " (" +
              std::to_string(static_cast<long>(100.0 * static_cast<double>(written) /
                                               static_cast<double>(total))) +
              " %)";
    }
    char rest[96];
    std::snprintf(rest, sizeof rest, " %.0f fps", rate);
    line += rest;
    if (expected_ > 0) {
      const double left = static_cast<double>(std::max(0L, expected_ - written)) / rate;
      if (left < 100)
        std::snprintf(rest, sizeof rest, " ~%.0f s", left);
      else
        std::snprintf(rest, sizeof rest, " ~%.0f min", left / 60);
      line += rest;
    }
    err_ << (tty_ ? "\r" : "") << line << (tty_ ? "   " : "\n") << std::flush;
  }

  const OverlayOptions& o_;
  Outputs& out_;
  const long expected_, hint_;
  std::ostream& err_;
  const bool tty_;
  Clock::time_point last_progress_ = run_start;
};

// 5. The reports, written beside the staged video and pose log, and everything renamed into
// place together, once every write has been checked.
int write_outputs(const OverlayOptions& o, const Scene& scene, Outputs& out, FrameSink& sink,
                  const RunFacts& facts, std::ostream& err);

}  // namespace artrack::app
