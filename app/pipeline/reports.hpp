// The overlay's reports, each fed frame by frame by the encoding end of the pipeline: the pose
// log (poses.csv), the frame-timing report (timing.json) and the TUM trajectories. Each is
// independent of the threads and of the files (it writes to a stream or returns text), so it can
// be tested alone.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "artrack/core/pose.hpp"
#include "artrack/core/pose_covariance.hpp"
#include "artrack/track/pose_stage.hpp"
#include "pipeline/stages.hpp"

namespace artrack::app {

// "%.9g" (or `format`) of a finite value; "" for NaN and infinities (an empty CSV cell).
std::string format_number(double v, const char* format = "%.9g");

// One row of poses.csv, as the pose log writes it.
struct PoseRow {
  long frame = 0;
  double time_s = 0;
  std::string target;
  track::TargetStatus status = track::TargetStatus::not_seen;  // ok: cam_from_target is the pose
  track::TrackMethod method = track::TrackMethod::none;
  Pose cam_from_target;
  double rms_px = 0;
  int points = 0;
  track::TrackState track = track::TrackState::none;  // poses.csv `track`
  double predicted_error = 0;  // NaN when not computed
  double confidence = 0;       // edge-tracked objects' evidence confidence, NaN elsewhere
  track::SmoothState smooth = track::SmoothState::none;  // with --smooth: what the filter did
  Pose smoothed;                                          // and its pose (when smooth != none)
  // Tags, boards, chessboards: the pose's 6x6 covariance and the corner noise it assumed
  // (track/pose_stage.hpp, TargetResult::covariance); NaN elsewhere.
  Mat6 covariance = Mat6::Constant(kNaN);
  double covariance_noise_px = kNaN;
  bool ok() const { return status == track::TargetStatus::ok; }
};

// poses.csv: one row per target and frame (docs/REFERENCE.md, "poses.csv").
class PoseLog {
 public:
  // The first line, with its newline; smooth: with the smoothed pose's columns; covariance:
  // then the covariance's (cov_noise_px and the 21 entries of its upper triangle).
  static std::string header(bool smooth = false, bool covariance = false);
  // The CSV row of one target's result, with its newline.
  static std::string row(long frame, double time_s, const track::TargetResult& t,
                         bool smooth = false, bool covariance = false);
  static PoseRow pose_row(long frame, double time_s, const track::TargetResult& t);
};

// The per-target figures of timing.json's "targets": frames with a pose, acquisitions, losses,
// jitter (RMS of the second difference of the pose over consecutive frames) and flips (a
// rotation jump of more than kFlipDeg that comes back within one frame: the planar ambiguity
// resolved the wrong way).
inline constexpr double kFlipDeg = 10.0;
// The jitter and flips of one pose sequence, taken a pose at a time: only the last two poses
// are kept, so that a target's summary costs the same after a million frames as after ten
// (its poses, kept whole, were 104 bytes a frame). The sums run in frame order, as a pass over
// the whole sequence would.
class JitterSum {
 public:
  void add(long frame, const Pose& pose);
  long poses() const { return poses_; }
  double rotation_deg() const;
  double translation() const;
  int flips() const { return flips_; }

 private:
  long poses_ = 0;
  std::pair<long, Pose> last_[2];  // the newest second
  double rot_sq_ = 0, trans_sq_ = 0;
  long count_ = 0;
  int flips_ = 0;
};

class TrackSummary {
 public:
  void add(long frame, const track::TargetResult& t);
  nlohmann::json json() const;

 private:
  struct Record {
    int acquisitions = 0, reacquisitions = 0, losses = 0, uncertain = 0;
    JitterSum poses;
    JitterSum smoothed;  // with --smooth
    int outliers = 0, resets = 0;
    // corner_object targets: frames the whole frame was searched, poses found so, frames the
    // search's budget ran out, and its time.
    int searches = 0, found_by_search = 0, exhausted = 0, relocalized = 0;
    double search_ms = 0, search_max_ms = 0;
  };
  std::map<std::string, Record> targets_;
};

// Facts about the whole run that timing.json reports beside the per-frame times.
struct RunFacts {
  double wall_s = 0;
  double process_cpu_ms = 0;  // all the process's CPU time during the run
  bool pipelined = true;
  int detect_workers = 1;
  std::string renderer, gl_backend, video;
  double fps = 0;
  int width = 0, height = 0;
  detect::AprilTagOptions detector;
  detect::TagGuideOptions guide;
  long guided_frames = 0, full_scans = 0;  // tag detection: frames searched in regions, whole
  std::map<std::string, long> full_scan_reasons;
};

// timing.json: per frame, and a summary with the first frame apart from the steady state, the
// CPU time per stage and the throughput bound on two cores.
class TimingReport {
 public:
  void add_frame(const FrameRecord& w, double latency_ms);
  void add_skipped(const FrameRecord& w);  // undecodable or of the wrong size
  void add_rows(long frame, const std::vector<track::TargetResult>& rows) {
    for (const auto& t : rows) targets_.add(frame, t);
  }
  long frames() const { return static_cast<long>(times_.size()); }
  long skipped() const { return static_cast<long>(skipped_.size()); }
  nlohmann::json json(const RunFacts& facts) const;
  // json(facts).dump(1), built without the per-frame list as a JSON tree.
  std::string text(const RunFacts& facts) const;

 private:
  nlohmann::json summary(const RunFacts& facts) const;
  nlohmann::json without_frames(const RunFacts& facts) const;
  nlohmann::json frames_json() const;

  // Per written frame, 128 bytes here (and a pose per posed target in TrackSummary, about
  // 100 bytes): timing.json's per-frame list is built from these at the end. It was kept as
  // JSON objects while running, about 1 KB a frame.
  std::vector<StageTimes> times_, cpu_times_;
  std::vector<double> latency_;
  std::vector<long> index_;
  std::vector<long> skipped_;
  long wrong_size_ = 0;
  TrackSummary targets_;
};

// One TUM line: `timestamp tx ty tz qx qy qz qw`, the camera in the target's frame
// (target_from_cam, the inverse of the pose the pipeline solves for).
std::string tum_line(double time_s, const Pose& cam_from_target);

// The TUM trajectories, one text per target (their files: tum_path in overlay.hpp).
class TumLog {
 public:
  void add(double time_s, const std::vector<track::TargetResult>& rows);
  // The file's whole text for a target: a comment line, then one line per posed frame.
  static std::string text(const std::string& target, const std::string& lines);
  const std::map<std::string, std::string>& lines() const { return lines_; }

 private:
  std::map<std::string, std::string> lines_;
};

}  // namespace artrack::app
