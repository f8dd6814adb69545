#include "pipeline/reports.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <thread>

#include "artrack/core/metrics.hpp"

#ifndef ARTRACK_VERSION
#define ARTRACK_VERSION "0"
#endif
#ifndef ARTRACK_BUILD_TYPE
#define ARTRACK_BUILD_TYPE "unknown"
#endif

namespace artrack::app {

namespace {

using nlohmann::json;

struct Summary {
  double mean = 0, p50 = 0, p90 = 0, p99 = 0, max = 0;
};
Summary summarize(std::vector<double> v) {
  Summary s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto pct = [&](double p) {
    const double pos = p * static_cast<double>(v.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(pos));
    const size_t hi = std::min(v.size() - 1, lo + 1);
    return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
  };
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.p50 = pct(0.5);
  s.p90 = pct(0.9);
  s.p99 = pct(0.99);
  s.max = v.back();
  return s;
}
json summary_json(const Summary& s) {
  return {{"mean", s.mean}, {"p50", s.p50}, {"p90", s.p90}, {"p99", s.p99}, {"max", s.max}};
}

}  // namespace

std::string format_number(double v, const char* format) {
  if (!std::isfinite(v)) return "";
  char b[64];
  std::snprintf(b, sizeof b, format, v);
  return b;
}

namespace {
// The covariance's parameters, in its order: the rotation error's small angles (w: omega),
// then the translation's error.
constexpr const char* kCovarianceAxes[6] = {"wx", "wy", "wz", "tx", "ty", "tz"};
}  // namespace

std::string PoseLog::header(bool smooth, bool covariance) {
  std::string h =
      "frame,time_s,target,status,method,rx,ry,rz,tx,ty,tz,reprojection_rms_px,points,"
      "track,predicted_error,confidence";
  if (smooth) h += ",smooth,smooth_rx,smooth_ry,smooth_rz,smooth_tx,smooth_ty,smooth_tz";
  if (covariance) {
    h += ",cov_noise_px";
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j)
        h += std::string(",cov_") + kCovarianceAxes[i] + "_" + kCovarianceAxes[j];
  }
  return h + "\n";
}

std::string PoseLog::row(long frame, double time_s, const track::TargetResult& t, bool smooth,
                         bool covariance) {
  std::ostringstream out;
  out << frame << "," << format_number(time_s, "%.6f") << "," << t.target << ","
      << track::to_string(t.status) << "," << track::to_string(t.method);
  if (t.ok()) {
    const Vec3 r = rodrigues_from_rotation(t.cam_from_target.rotation);
    const Vec3& tr = t.cam_from_target.translation;
    out << "," << format_number(r.x()) << "," << format_number(r.y()) << ","
        << format_number(r.z()) << "," << format_number(tr.x()) << "," << format_number(tr.y())
        << "," << format_number(tr.z()) << "," << format_number(t.rms_px, "%.4f") << ","
        << t.points;
  } else {
    out << ",,,,,,,," << t.points;
  }
  out << "," << track::to_string(t.track) << ",";
  if (std::isfinite(t.predicted_error)) out << format_number(t.predicted_error, "%.5f");
  out << ",";
  if (t.ok() && std::isfinite(t.confidence)) out << format_number(t.confidence, "%.3f");
  if (smooth) {
    out << "," << track::to_string(t.smooth);
    if (t.smooth != track::SmoothState::none) {
      const Vec3 r = rodrigues_from_rotation(t.smoothed.rotation);
      const Vec3& tr = t.smoothed.translation;
      for (double v : {r.x(), r.y(), r.z(), tr.x(), tr.y(), tr.z()}) out << "," << format_number(v);
    } else {
      out << ",,,,,,";
    }
  }
  if (covariance) {
    // Empty cells where there is none (no pose, or a corner_object target).
    const bool has = t.ok() && t.covariance.allFinite();
    out << "," << (has ? format_number(t.covariance_noise_px, "%.4f") : "");
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) out << "," << (has ? format_number(t.covariance(i, j)) : "");
  }
  out << "\n";
  return out.str();
}

PoseRow PoseLog::pose_row(long frame, double time_s, const track::TargetResult& t) {
  return {frame,    time_s,   t.target, t.status,          t.method, t.cam_from_target,
          t.rms_px, t.points, t.track,  t.predicted_error, t.ok() ? t.confidence : kNaN,
          t.smooth, t.smoothed, t.covariance, t.covariance_noise_px};
}

void TrackSummary::add(long frame, const track::TargetResult& t) {
  Record& r = targets_[t.target];
  if (t.track == track::TrackState::acquired || t.track == track::TrackState::reacquired)
    ++r.acquisitions;
  r.reacquisitions += t.track == track::TrackState::reacquired;
  if (t.track == track::TrackState::lost) ++r.losses;
  r.uncertain += t.track == track::TrackState::uncertain;
  if (t.ok()) r.poses.add(frame, t.cam_from_target);
  if (t.smooth != track::SmoothState::none) r.smoothed.add(frame, t.smoothed);
  r.outliers += t.smooth == track::SmoothState::outlier;
  r.resets += t.smooth == track::SmoothState::reset;
  if (t.searched) {
    ++r.searches;
    r.found_by_search += t.found_by_search && !t.relocalized && t.ok();
    r.relocalized += t.relocalized && t.ok();
    r.exhausted += t.search_exhausted;
    r.search_ms += t.search_ms;
    r.search_max_ms = std::max(r.search_max_ms, t.search_ms);
  }
}

// Jitter: the RMS of the second difference over consecutive frames, rotation in degrees and
// translation; flips: a rotation jump of more than kFlipDeg that comes back within one frame.
void JitterSum::add(long frame, const Pose& pose) {
  if (++poses_ >= 3 && frame == last_[1].first + 1 && last_[1].first == last_[0].first + 1) {
    const Pose& a = last_[0].second;
    const Pose& b = last_[1].second;
    const Pose& c = pose;
    // Second differences: (c - b) - (b - a), in translation and in rotation angle.
    const Vec3 dt = (c.translation - b.translation) - (b.translation - a.translation);
    const Mat3 rb = b.rotation * a.rotation.transpose(), rc = c.rotation * b.rotation.transpose();
    const double dr = rotation_error_rad(rb, rc) * 180 / M_PI;
    rot_sq_ += dr * dr;
    trans_sq_ += dt.squaredNorm();
    ++count_;
    const double jump_in = rotation_error_rad(a.rotation, b.rotation) * 180 / M_PI;
    const double back = rotation_error_rad(a.rotation, c.rotation) * 180 / M_PI;
    if (jump_in > kFlipDeg && back < kFlipDeg / 2) ++flips_;
  }
  last_[0] = last_[1];
  last_[1] = {frame, pose};
}

double JitterSum::rotation_deg() const {
  return count_ ? std::sqrt(rot_sq_ / static_cast<double>(count_)) : 0.0;
}

double JitterSum::translation() const {
  return count_ ? std::sqrt(trans_sq_ / static_cast<double>(count_)) : 0.0;
}

json TrackSummary::json() const {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [name, track] : targets_) {
    const JitterSum& raw = track.poses;
    out[name] = {{"frames_with_pose", raw.poses()},
                 {"acquisitions", track.acquisitions},
                 {"reacquisitions", track.reacquisitions},
                 {"losses", track.losses},
                 {"uncertain_frames", track.uncertain},
                 {"jitter_rotation_deg", raw.rotation_deg()},
                 {"jitter_translation", raw.translation()},
                 {"flips", raw.flips()}};
    if (track.searches > 0)
      out[name]["search"] = {{"frames", track.searches},
                             {"found", track.found_by_search},
                             {"relocalized", track.relocalized},
                             {"budget_exhausted", track.exhausted},
                             {"mean_ms", track.search_ms / track.searches},
                             {"max_ms", track.search_max_ms}};
    if (track.smoothed.poses() > 0) {
      const JitterSum& s = track.smoothed;
      out[name]["smoothed"] = {{"frames", s.poses()},
                               {"outliers", track.outliers},
                               {"resets", track.resets},
                               {"jitter_rotation_deg", s.rotation_deg()},
                               {"jitter_translation", s.translation()},
                               {"flips", s.flips()}};
    }
  }
  return out;
}

void TimingReport::add_frame(const FrameRecord& w, double latency_ms) {
  times_.push_back(w.times);
  cpu_times_.push_back(w.cpu);
  latency_.push_back(latency_ms);
  index_.push_back(w.index);
}

nlohmann::json TimingReport::frames_json() const {
  nlohmann::json frames = nlohmann::json::array();
  for (size_t i = 0; i < times_.size(); ++i) {
    nlohmann::json f = {{"frame", index_[i]}, {"latency_ms", latency_[i]}};
    for (int s = 0; s < 6; ++s) f[std::string(kStages[s]) + "_ms"] = stage(times_[i], s);
    frames.push_back(std::move(f));
  }
  return frames;
}

void TimingReport::add_skipped(const FrameRecord& w) {
  skipped_.push_back(w.index);
  wrong_size_ += w.corrupt_reason.rfind("frame is ", 0) == 0;
}

json TimingReport::summary(const RunFacts& facts) const {
  const long written = frames();
  nlohmann::json summary;
  summary["frames"] = written;
  summary["corrupt_frames"] = skipped_.size();
  summary["wrong_size_frames"] = wrong_size_;
  summary["wall_s"] = facts.wall_s;
  summary["fps"] = static_cast<double>(written) / std::max(facts.wall_s, 1e-9);
  if (times_.empty()) return summary;
  nlohmann::json first_frame = {{"latency_ms", latency_.front()}};
  for (int s = 0; s < 6; ++s) first_frame[std::string(kStages[s]) + "_ms"] = stage(times_[0], s);
  summary["first_frame"] = first_frame;
  // The steady state leaves the first frame out (it pays for every lazy initialisation).
  const size_t from = times_.size() > 1 ? 1 : 0;
  nlohmann::json steady, steady_cpu;
  double total_work = 0;
  double mean[6] = {};
  for (int s = 0; s < 6; ++s) {
    std::vector<double> wall, cpu;
    for (size_t i = from; i < times_.size(); ++i) {
      wall.push_back(stage(times_[i], s));
      cpu.push_back(stage(cpu_times_[i], s));
    }
    steady[kStages[s]] = summary_json(summarize(wall));
    const Summary c = summarize(cpu);
    steady_cpu[kStages[s]] = summary_json(c);
    total_work += c.mean;
    mean[s] = c.mean;
  }
  // The serial stages of the pipeline: decode; detection, shared by its workers; the search
  // around predictions (detection too, but on the pose thread), pose, render and composite
  // on one thread; encode. Sequentially, everything is one stage.
  double tracked_detect = 0;
  for (size_t i = from; i < cpu_times_.size(); ++i) tracked_detect += cpu_times_[i].detect_tracked;
  tracked_detect /= static_cast<double>(cpu_times_.size() - from);
  const double slowest =
      facts.pipelined
          ? std::max({mean[0], (mean[1] - tracked_detect) / facts.detect_workers,
                      tracked_detect + mean[2] + mean[3] + mean[4], mean[5]})
          : total_work;
  std::vector<double> lat(latency_.begin() + static_cast<long>(from), latency_.end());
  steady["latency"] = summary_json(summarize(lat));
  summary["steady_state_ms"] = steady;
  summary["steady_state_cpu_ms"] = steady_cpu;
  // What two cores could do with this work per frame: all the CPU time the process spent per
  // frame (the stages plus FFmpeg's and llvmpipe's helper threads) over two, or the slowest
  // serial stage if that is larger (the whole frame when not pipelined).
  const double process_ms = facts.process_cpu_ms / static_cast<double>(written);
  const double bound_ms =
      std::max(facts.pipelined ? std::max(total_work, process_ms) / 2 : total_work, slowest);
  summary["work_per_frame_ms"] = total_work;  // stage CPU time (the stages' own threads)
  summary["process_cpu_per_frame_ms"] = process_ms;
  summary["bound_fps"] = 1000.0 / bound_ms;
  return summary;
}

json TimingReport::json(const RunFacts& facts) const {
  nlohmann::json j = without_frames(facts);
  j["frames"] = frames_json();
  return j;
}

std::string TimingReport::text(const RunFacts& facts) const {
  // json(facts).dump(1), without the per-frame list as a JSON tree (about 1 KB a frame, the
  // largest part of a long run's memory at its end): each frame's object is dumped alone
  // and indented to its depth in the report, in its place.
  nlohmann::json j = without_frames(facts);
  const std::string placeholder = "\x01frames\x01";
  j["frames"] = placeholder;
  std::string text = j.dump(1);
  std::string frames;
  if (times_.empty()) {
    frames = "[]";
  } else {
    frames = "[\n";
    for (size_t i = 0; i < times_.size(); ++i) {
      nlohmann::json f = {{"frame", index_[i]}, {"latency_ms", latency_[i]}};
      for (int s = 0; s < 6; ++s) f[std::string(kStages[s]) + "_ms"] = stage(times_[i], s);
      const std::string one = f.dump(1);
      frames += "  ";
      for (char c : one) {
        frames += c;
        if (c == '\n') frames += "  ";
      }
      frames += i + 1 < times_.size() ? ",\n" : "\n";
    }
    frames += " ]";
  }
  const std::string quoted = nlohmann::json(placeholder).dump();
  text.replace(text.find(quoted), quoted.size(), frames);
  return text;
}

json TimingReport::without_frames(const RunFacts& facts) const {
  const detect::AprilTagOptions& d = facts.detector;
  return {{"version", ARTRACK_VERSION},
          {"build_type", ARTRACK_BUILD_TYPE},
          {"machine", {{"cores", std::thread::hardware_concurrency()}}},
          {"renderer", facts.renderer},
          {"gl_backend", facts.gl_backend},
          {"pipelined", facts.pipelined},
          {"detect_workers", facts.detect_workers},
          {"input",
           {{"video", facts.video}, {"fps", facts.fps}, {"width", facts.width},
            {"height", facts.height}}},
          {"detector",
           {{"family", d.family},
            {"quad_decimate", d.quad_decimate},
            {"quad_sigma", d.quad_sigma},
            {"nthreads", d.nthreads},
            {"refine_edges", d.refine_edges},
            {"decode_sharpening", d.decode_sharpening},
            {"max_hamming", d.max_hamming},
            {"refine_corners", d.refine_corners}}},
          {"tag_detection",
           {{"guided", facts.guide.enabled},
            {"full_scan_every", facts.guide.full_scan_every},
            {"guided_frames", facts.guided_frames},
            {"full_scans", facts.full_scans},
            {"full_scan_reasons", facts.full_scan_reasons}}},
          {"summary", summary(facts)},
          {"targets", targets_.json()},
          {"corrupt_frames", skipped_}};
}

std::string tum_line(double time_s, const Pose& cam_from_target) {
  // TUM RGB-D's trajectory format: the camera's position and orientation in the world (here the
  // target's frame), orientation as a unit quaternion with the scalar last.
  const Pose target_from_cam = cam_from_target.inverse();
  Eigen::Quaterniond q(target_from_cam.rotation);
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // the same rotation; w >= 0 for a stable log
  const Vec3& t = target_from_cam.translation;
  char line[256];
  std::snprintf(line, sizeof line, "%.6f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", time_s, t.x(),
                t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  return line;
}

void TumLog::add(double time_s, const std::vector<track::TargetResult>& rows) {
  for (const auto& t : rows)
    if (t.ok()) lines_[t.target] += tum_line(time_s, t.cam_from_target);
}

std::string TumLog::text(const std::string& target, const std::string& lines) {
  return "# artrack " ARTRACK_VERSION ": camera trajectory in the frame of target " + target +
         " (timestamp tx ty tz qx qy qz qw)\n" + lines;
}

}  // namespace artrack::app
