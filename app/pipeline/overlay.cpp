#include "pipeline/overlay.hpp"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cctype>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "artrack/core/metrics.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/detect/chessboard.hpp"
#include "artrack/detect/video_source.hpp"
#include "artrack/render/composite.hpp"
#include "artrack/render/distortion_warp.hpp"
#include "artrack/render/gl_context.hpp"
#include "artrack/render/renderer.hpp"
#include "pipeline/bounded_queue.hpp"
#include "pipeline/output_files.hpp"
#include "pipeline/stages.hpp"
#include "pipeline/scene.hpp"
#include "commands/solve_command.hpp"

#ifndef ARTRACK_DATA_DIR
#define ARTRACK_DATA_DIR "data"
#endif
#ifndef ARTRACK_VERSION
#define ARTRACK_VERSION "0"
#endif
#ifndef ARTRACK_BUILD_TYPE
#define ARTRACK_BUILD_TYPE "unknown"
#endif

namespace artrack::app {

namespace {

namespace fs = std::filesystem;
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

std::string fmt(double v, const char* f = "%.9g") {
  if (!std::isfinite(v)) return "";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

// Jitter: the RMS of the second difference of the pose over consecutive frames (a smooth camera
// path has almost none; detector noise shows up in full). Flips: frames whose rotation jumps
// by more than kFlipDeg from the previous frame and back within one frame, the mark of the
// planar ambiguity resolved the wrong way.
constexpr double kFlipDeg = 10.0;

template <typename Tracks>
json target_report(const Tracks& tracks) {
  json out = json::object();
  for (const auto& [name, track] : tracks) {
    double rot_sq = 0, trans_sq = 0;
    int count = 0, flips = 0;
    const auto& p = track.poses;
    for (size_t i = 2; i < p.size(); ++i) {
      if (p[i].first != p[i - 1].first + 1 || p[i - 1].first != p[i - 2].first + 1) continue;
      const Pose& a = p[i - 2].second;
      const Pose& b = p[i - 1].second;
      const Pose& c = p[i].second;
      // Second differences: (c - b) - (b - a), in translation and in rotation angle.
      const Vec3 dt = (c.translation - b.translation) - (b.translation - a.translation);
      const Mat3 rb = b.rotation * a.rotation.transpose(), rc = c.rotation * b.rotation.transpose();
      const double dr = rotation_error_rad(rb, rc) * 180 / M_PI;
      rot_sq += dr * dr;
      trans_sq += dt.squaredNorm();
      ++count;
      const double jump_in = rotation_error_rad(a.rotation, b.rotation) * 180 / M_PI;
      const double back = rotation_error_rad(a.rotation, c.rotation) * 180 / M_PI;
      if (jump_in > kFlipDeg && back < kFlipDeg / 2) ++flips;
    }
    out[name] = {{"frames_with_pose", p.size()},
                 {"acquisitions", track.acquisitions},
                 {"losses", track.losses},
                 {"jitter_rotation_deg", count ? std::sqrt(rot_sq / count) : 0.0},
                 {"jitter_translation", count ? std::sqrt(trans_sq / count) : 0.0},
                 {"flips", flips}};
  }
  return out;
}

bool parse_frame_range(const std::string& text, long* first, long* last, std::string* error) {
  const auto colon = text.find(':');
  const auto whole_number = [](const std::string& part, long* value) {
    if (part.empty()) return true;
    if (part.size() > 15 || part.find_first_not_of("0123456789") != std::string::npos)
      return false;
    *value = std::stol(part);
    return true;
  };
  long a = 0, b = -1;
  if (colon == std::string::npos || !whole_number(text.substr(0, colon), &a) ||
      !whole_number(text.substr(colon + 1), &b) || (b >= 0 && b <= a)) {
    *error = "--frames: must be START:END with 0 <= START < END (END may be empty)";
    return false;
  }
  *first = a;
  *last = b;
  return true;
}

std::string tum_path(const std::string& path, const std::string& target, bool single_target) {
  if (single_target) return path;
  std::string name = target;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '-';
  const fs::path p(path);
  return (p.parent_path() / (p.stem().string() + "_" + name + p.extension().string())).string();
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

int run_overlay(const OverlayOptions& options_in) {
  OverlayOptions o = options_in;
  std::ostream& err = o.log ? *o.log : std::cerr;
  const std::string data = ARTRACK_DATA_DIR;
  if (o.video.empty()) o.video = data + "/sample/sample.mp4";
  if (o.calib.empty()) o.calib = data + "/sample/calib.yml";
  if (o.scene.empty()) o.scene = data + "/sample/scene.json";

  std::string error;
  // Options first, before any file is read or written.
  if (o.codec.size() != 4) {
    err << "--codec: must be a four-character code (mp4v, avc1, MJPG)\n";
    return kExitBadInput;
  }
  const auto backend = render::gl_backend_from_string(o.gl_backend);
  if (!backend) {
    err << "--gl-backend: must be osmesa or egl\n";
    return kExitBadInput;
  }
  if (!o.tum.empty() && fs::is_directory(o.tum)) {
    err << "--tum: " << o.tum << " is a folder; give a file name\n";
    return kExitBadInput;
  }
  if (!check_run_paths({{"--video", o.video}, {"--calib", o.calib}, {"--scene", o.scene}},
                       {{"--out", o.out}, {"--poses", o.poses}, {"--timing", o.timing},
                        {"--tum", o.tum}},
                       &error)) {
    err << error << "\n";
    return kExitBadInput;
  }
  const auto calib = detect::load_calibration(o.calib, &error);
  if (!calib) {
    err << error << "\n";
    return kExitBadInput;
  }
  const auto scene = load_scene(o.scene, &error);
  if (!scene) {
    err << error << "\n";
    return kExitBadInput;
  }
  auto detector = detect::AprilTagDetector::create(o.detector, &error);
  if (!detector) {
    err << "detector options: " << error << "\n";
    return kExitBadInput;
  }
  auto source = detect::open_video_source(o.video, &error);
  if (!source) {
    err << error << "\n";
    return kExitBadInput;
  }
  // A range past the end, refused before decoding the whole video when the source can tell
  // its length (an image list exactly; a container from its header).
  if (source->frame_count_hint() > 0 && o.first_frame >= source->frame_count_hint()) {
    err << "--frames: START " << o.first_frame << " is past the end of " << o.video << " ("
        << source->frame_count_hint() << " frames)\n";
    return kExitBadInput;
  }
  // The first decodable frame fixes the size; it must match the calibration.
  cv::Mat first;
  long index = 0;
  std::vector<std::pair<long, std::string>> corrupt_early;
  for (;;) {
    const detect::ReadStatus s = source->read(first);
    if (s == detect::ReadStatus::end) {
      err << o.video << ": no decodable frame\n";
      return kExitBadInput;
    }
    if (s == detect::ReadStatus::frame) break;
    corrupt_early.emplace_back(index++, source->current_name());
  }
  if (first.cols != calib->image_width || first.rows != calib->image_height) {
    err << o.calib << ": image_width x image_height " << calib->image_width << "x"
              << calib->image_height << " does not match the video's " << first.cols << "x"
              << first.rows << " (" << o.video << ")\n";
    return kExitBadInput;
  }
  for (const auto& t : scene->targets)
    if ((t.kind == detect::TargetModel::Kind::tags ||
         t.kind == detect::TargetModel::Kind::tag_family) &&
        t.family != o.detector.family) {
      err << o.scene << ": target " << t.name << " uses tag family " << t.family
                << " but the detector looks for " << o.detector.family << " (--family)\n";
      return kExitBadInput;
    }
  // One detector per detection worker (a libapriltag detector serves one call at a time).
  std::vector<DetectStage> detect_stages;
  detect_stages.emplace_back(*scene, std::move(detector));
  if (o.pipelined)
    for (int i = 1; i < kDetectWorkers; ++i)
      detect_stages.emplace_back(*scene, detect::AprilTagDetector::create(o.detector, &error));
  TrackStage tracker(*scene, *calib, o.assumed_noise_px);
  const double fps = source->fps();
  // Outputs: exclusive temporaries beside the final names, renamed into place at the end
  // (output_files.hpp); destroyed, they remove themselves.
  StagedFile out_file, poses_file, timing_file;
  for (auto [file, path, label] : {std::tuple{&out_file, &o.out, "--out"},
                                   {&poses_file, &o.poses, "--poses"},
                                   {&timing_file, &o.timing, "--timing"}})
    if (!file->create(*path, &error)) {
      err << label << " " << error << "\n";
      return kExitBadInput;
    }
  // TUM trajectories: one per target, kept in memory and written with the other outputs.
  const bool single_target =
      scene->targets.size() == 1 &&
      scene->targets[0].kind != detect::TargetModel::Kind::tag_family;
  std::map<std::string, std::string> tum_text;
  cv::VideoWriter writer(out_file.temp(), cv::CAP_FFMPEG,
                         cv::VideoWriter::fourcc(o.codec[0], o.codec[1], o.codec[2], o.codec[3]),
                         fps, first.size());
  if (!writer.isOpened()) {
    err << "--out " << o.out << ": the video writer does not take codec " << o.codec
        << " for this container (try mp4v for .mp4, MJPG for .avi)\n";
    return kExitBadInput;
  }
  std::ofstream poses(poses_file.temp(), std::ios::trunc);
  if (!poses) {
    err << "--poses " << o.poses << ": cannot open for writing\n";
    return kExitBadInput;
  }
  poses << "frame,time_s,target,status,method,rx,ry,rz,tx,ty,tz,reprojection_rms_px,points,"
           "track,predicted_error\n";

  // llvmpipe's own render threads compete with the pipeline's stages for the two cores; with
  // none (rendering on the render stage's thread) the whole pipeline ran faster here
  // (BENCHMARKS.md). A value the user set is kept.
  setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
  Drawer drawer(*scene, *calib, *backend, o.draw_evidence);
  // Progress and results, kept by the encoding end of the pipeline.
  json frames_json = json::array();
  std::vector<StageTimes> times, cpu_times;
  std::vector<double> latency;
  std::vector<long> corrupt_frames;
  long wrong_size_frames = 0;
  // Per-target tracking record, for the lost/re-acquired marks and the jitter and flip figures.
  struct TrackRecord {
    int acquisitions = 0, losses = 0;
    std::vector<std::pair<long, Pose>> poses;
  };
  std::map<std::string, TrackRecord> tracks;
  long written = 0, seen_frames = 0;
  const long hint = source->frame_count_hint();
  const long expected =
      hint > 0 ? std::min(hint, o.last_frame < 0 ? hint : o.last_frame) - o.first_frame : -1;
  std::atomic<bool> cancelled{false};
  const bool tty = isatty(2);
  const auto run_start = Clock::now();
  const double run_cpu_start = process_cpu_ms();
  auto last_progress = run_start;

  auto encode = [&](Work& w) {
    if (w.corrupt) {
      err << w.corrupt_name << ": " << w.corrupt_reason << "; skipped\n";
      corrupt_frames.push_back(w.index);
      wrong_size_frames += w.corrupt_reason.rfind("frame is ", 0) == 0;
      return;
    }
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_ms();
    writer.write(w.frame);
    const auto t1 = Clock::now();
    w.times.encode = ms_between(t0, t1);
    w.cpu.encode = thread_cpu_ms() - c0;
    bool any = false;
    for (const track::TargetResult& t : w.targets) {
      poses << w.index << "," << fmt(w.time_s, "%.6f") << "," << t.target << ","
            << track::to_string(t.status) << "," << track::to_string(t.method);
      TrackRecord& track = tracks[t.target];
      if (t.track == track::TrackState::acquired || t.track == track::TrackState::reacquired)
        ++track.acquisitions;
      if (t.track == track::TrackState::lost) ++track.losses;
      if (t.ok()) {
        any = true;
        const Vec3 r = rodrigues_from_rotation(t.cam_from_target.rotation);
        const Vec3& tr = t.cam_from_target.translation;
        poses << "," << fmt(r.x()) << "," << fmt(r.y()) << "," << fmt(r.z()) << "," << fmt(tr.x())
              << "," << fmt(tr.y()) << "," << fmt(tr.z()) << "," << fmt(t.rms_px, "%.4f") << ","
              << t.points;
        track.poses.push_back({w.index, t.cam_from_target});
      } else {
        poses << ",,,,,,,," << t.points;
      }
      poses << "," << track::to_string(t.track) << ",";
      if (std::isfinite(t.predicted_error)) poses << fmt(t.predicted_error, "%.5f");
      poses << "\n";
      if (t.ok() && !o.tum.empty()) tum_text[t.target] += tum_line(w.time_s, t.cam_from_target);
      if (o.report)
        o.report->rows.push_back({w.index, w.time_s, t.target, t.status, t.method,
                                  t.cam_from_target, t.rms_px, t.points, t.track,
                                  t.predicted_error});
    }
    seen_frames += any;
    times.push_back(w.times);
    cpu_times.push_back(w.cpu);
    latency.push_back(ms_between(w.started, t1));
    json f = {{"frame", w.index}, {"latency_ms", latency.back()}};
    for (int s = 0; s < 6; ++s) f[std::string(kStages[s]) + "_ms"] = stage(w.times, s);
    frames_json.push_back(f);
    ++written;
    const auto now = Clock::now();
    if (o.progress && ms_between(last_progress, now) > (tty ? 500 : 5000)) {
      last_progress = now;
      const double elapsed = ms_between(run_start, now) / 1000;
      const double rate = static_cast<double>(written) / std::max(elapsed, 1e-9);
      char line[160];
      if (hint > 0) {
        const long end = std::min(hint, o.last_frame < 0 ? hint : o.last_frame);
        const double left =
            std::max(0.0, static_cast<double>(end - o.first_frame - written) / rate);
        std::snprintf(line, sizeof line, "overlay: %ld frames, %.1f fps, ~%.0f s left", written,
                      rate, left);
      } else {
        std::snprintf(line, sizeof line, "overlay: %ld frames, %.1f fps", written, rate);
      }
      err << (tty ? "\r" : "") << line << (tty ? "   " : "\n") << std::flush;
    }
    if (o.on_frame && !cancelled && !o.on_frame(written, expected)) cancelled = true;
  };

  // The decoder hands out frames in order, with the one already read first.
  bool first_pending = true;
  auto next = [&](Work& w) -> bool {
    for (;;) {
      if (cancelled || (o.stop_signal && o.stop_signal->load() != 0)) return false;
      if (o.last_frame >= 0 && index >= o.last_frame) return false;
      const auto t0 = Clock::now();
      const double c_start = thread_cpu_ms();
      detect::ReadStatus s;
      if (!corrupt_early.empty()) {
        w = Work{};
        w.index = corrupt_early.front().first;
        w.corrupt = true;
        w.corrupt_name = corrupt_early.front().second;
        w.corrupt_reason = "cannot decode this frame";
        corrupt_early.erase(corrupt_early.begin());
        w.started = t0;
        if (w.index < o.first_frame) continue;
        return true;
      }
      if (first_pending) {
        first_pending = false;
        s = detect::ReadStatus::frame;
        w = Work{};
        w.frame = first;
      } else {
        w = Work{};
        s = source->read(w.frame);
      }
      if (s == detect::ReadStatus::end) return false;
      w.cpu.decode = thread_cpu_ms() - c_start;
      w.index = index++;
      w.time_s = static_cast<double>(w.index) / fps;
      w.started = t0;
      w.times.decode = ms_between(t0, Clock::now());
      if (s == detect::ReadStatus::corrupt) {
        w.corrupt = true;
        w.corrupt_name = source->current_name();
        w.corrupt_reason = "cannot decode this frame";
      } else if (w.frame.size() != first.size()) {
        // Every stage assumes the calibration's size (the compositor writes into the frame):
        // a frame of another size is skipped, counted and named, and absent from every output.
        w.corrupt = true;
        w.corrupt_name = source->current_name();
        w.corrupt_reason = "frame is " + std::to_string(w.frame.cols) + "x" +
                           std::to_string(w.frame.rows) + ", not the calibration's " +
                           std::to_string(first.cols) + "x" + std::to_string(first.rows);
        w.frame.release();
      }
      if (w.index < o.first_frame) continue;
      return true;
    }
  };

  std::string failure;
  if (!o.pipelined) {
    if (!drawer.init(&failure)) {
      err << "render: " << failure << "\n";
      return kExitFailure;
    }
    Work w;
    while (next(w)) {
      if (!w.corrupt) {
        detect_stages[0].process(w);
        tracker.process(w);
        drawer.process(w);
      }
      encode(w);
    }
  } else {
    // decode -> detect (two workers) -> pose+render+composite (in frame order) -> encode (this
    // thread), with bounded queues between them so that both cores stay busy and memory stays
    // flat.
    BoundedQueue<Work> decoded(o.queue_capacity), drawn(o.queue_capacity);
    OrderedQueue<Work> detected(o.queue_capacity + kDetectWorkers);
    std::atomic<bool> draw_failed{false};
    std::thread decode_thread([&] {
      Work w;
      long seq = 0;
      while (next(w)) {
        w.seq = seq++;
        if (!decoded.push(std::move(w))) break;
      }
      decoded.close();
    });
    std::vector<std::thread> detect_threads;
    std::atomic<int> detect_running{static_cast<int>(detect_stages.size())};
    for (auto& stage_worker : detect_stages)
      detect_threads.emplace_back([&, worker = &stage_worker] {
        while (auto w = decoded.pop()) {
          if (!w->corrupt) worker->process(*w);
          const long seq = w->seq;
          if (!detected.push(seq, std::move(*w))) break;
        }
        if (--detect_running == 0) detected.close();
      });
    std::thread draw_thread([&] {
      if (!drawer.init(&failure)) {
        draw_failed = true;
        decoded.close();
        detected.close();
        drawn.close();
        return;
      }
      while (auto w = detected.pop()) {
        if (!w->corrupt) {
          tracker.process(*w);
          drawer.process(*w);
        }
        if (!drawn.push(std::move(*w))) break;
      }
      drawn.close();
    });
    while (auto w = drawn.pop()) encode(*w);
    decode_thread.join();
    for (auto& t : detect_threads) t.join();
    draw_thread.join();
    if (draw_failed) {
      err << "render: " << failure << "\n";
      writer.release();
      return kExitFailure;
    }
  }
  writer.release();
  poses.flush();
  poses.close();
  const auto stopped = [&]() -> int {  // a signal, or on_frame's word: nothing is kept
    const int sig = o.stop_signal ? o.stop_signal->load() : 0;
    if (sig != 0) {
      err << (o.progress && tty ? "\n" : "") << "overlay: stopped by "
          << (sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "a signal") << " after "
          << written << " frames; no output written\n";
      return 128 + sig;
    }
    if (cancelled) {
      err << (o.progress && tty ? "\n" : "") << "overlay: cancelled after " << written
          << " frames; no output written\n";
      return kExitCancelled;
    }
    return 0;
  };
  if (const int code = stopped()) return code;
  // Every write is checked: the pose log's stream, and the video by reading back its frame
  // count (VideoWriter::write reports nothing; a full disk leaves a truncated container).
  if (!poses) {
    err << "--poses " << o.poses << ": cannot write (disk full?); no output written\n";
    return kExitFailure;
  }
  if (written > 0) {
    cv::VideoCapture check(out_file.temp(), cv::CAP_FFMPEG);
    const double frames_in_file = check.isOpened() ? check.get(cv::CAP_PROP_FRAME_COUNT) : -1;
    if (!(frames_in_file > 0) || std::abs(frames_in_file - static_cast<double>(written)) > 1) {
      err << "--out " << o.out << ": the video could not be written completely ("
          << (frames_in_file > 0 ? std::to_string(static_cast<long>(frames_in_file)) : "no")
          << " of " << written << " frames readable; disk full?); no output written\n";
      return kExitFailure;
    }
  }
  const double wall_s = ms_between(run_start, Clock::now()) / 1000;
  const double run_cpu_ms = process_cpu_ms() - run_cpu_start;
  if (o.progress) err << (tty ? "\n" : "");

  // Timing report: per frame, and a summary with the first frame apart from the steady state.
  json summary;
  summary["frames"] = written;
  summary["corrupt_frames"] = corrupt_frames.size();
  summary["wrong_size_frames"] = wrong_size_frames;
  summary["wall_s"] = wall_s;
  summary["fps"] = static_cast<double>(written) / std::max(wall_s, 1e-9);
  if (!times.empty()) {
    json first_frame = {{"latency_ms", latency.front()}};
    for (int s = 0; s < 6; ++s) first_frame[std::string(kStages[s]) + "_ms"] = stage(times[0], s);
    summary["first_frame"] = first_frame;
    json steady, steady_cpu;
    double total_work = 0;
    double mean[6] = {};
    for (int s = 0; s < 6; ++s) {
      std::vector<double> wall, cpu;
      for (size_t i = 1; i < times.size(); ++i) {
        wall.push_back(stage(times[i], s));
        cpu.push_back(stage(cpu_times[i], s));
      }
      if (wall.empty()) {
        wall.push_back(stage(times[0], s));
        cpu.push_back(stage(cpu_times[0], s));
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
    for (size_t i = times.size() > 1 ? 1 : 0; i < cpu_times.size(); ++i)
      tracked_detect += cpu_times[i].detect_tracked;
    tracked_detect /= static_cast<double>(cpu_times.size() > 1 ? cpu_times.size() - 1 : 1);
    const int workers = o.pipelined ? kDetectWorkers : 1;
    const double slowest =
        o.pipelined ? std::max({mean[0], (mean[1] - tracked_detect) / workers,
                                tracked_detect + mean[2] + mean[3] + mean[4], mean[5]})
                    : total_work;
    std::vector<double> lat(latency.begin() + (latency.size() > 1 ? 1 : 0), latency.end());
    steady["latency"] = summary_json(summarize(lat));
    summary["steady_state_ms"] = steady;
    summary["steady_state_cpu_ms"] = steady_cpu;
    // What two cores could do with this work per frame: all the CPU time the process spent per
    // frame (the stages plus FFmpeg's and llvmpipe's helper threads) over two, or the slowest
    // serial stage if that is larger (the whole frame when not pipelined).
    const double process_ms = run_cpu_ms / static_cast<double>(written);
    const double bound_ms =
        std::max(o.pipelined ? std::max(total_work, process_ms) / 2 : total_work, slowest);
    summary["work_per_frame_ms"] = total_work;  // stage CPU time (the stages' own threads)
    summary["process_cpu_per_frame_ms"] = process_ms;
    summary["bound_fps"] = 1000.0 / bound_ms;
  }
  json report = {
      {"version", ARTRACK_VERSION},
      {"build_type", ARTRACK_BUILD_TYPE},
      {"machine", {{"cores", std::thread::hardware_concurrency()}}},
      {"renderer", drawer.renderer_name()},
      {"gl_backend", o.gl_backend},
      {"pipelined", o.pipelined},
      {"detect_workers", o.pipelined ? kDetectWorkers : 1},
      {"input", {{"video", o.video}, {"fps", fps}, {"width", first.cols}, {"height", first.rows}}},
      {"detector",
       {{"family", o.detector.family},
        {"quad_decimate", o.detector.quad_decimate},
        {"quad_sigma", o.detector.quad_sigma},
        {"nthreads", o.detector.nthreads},
        {"refine_edges", o.detector.refine_edges},
        {"decode_sharpening", o.detector.decode_sharpening},
        {"max_hamming", o.detector.max_hamming},
        {"refine_corners", o.detector.refine_corners}}},
      {"summary", summary},
      {"targets", target_report(tracks)},
      {"corrupt_frames", corrupt_frames},
      {"frames", frames_json}};
  if (written == 0) {
    err << o.video << ": no frame in the requested range\n";
    return kExitBadInput;
  }
  if (!write_text_checked(timing_file.temp(), report.dump(1) + "\n")) {
    err << "--timing " << o.timing << ": cannot write (disk full?); no output written\n";
    return kExitFailure;
  }
  std::vector<StagedFile> tum_staged(tum_text.size());
  std::vector<StagedFile*> commit = {&out_file, &poses_file, &timing_file};
  std::vector<std::string> tum_files;
  size_t k = 0;
  for (const auto& [target, text] : tum_text) {
    const std::string path = tum_path(o.tum, target, single_target);
    if (!check_run_paths({{"--video", o.video}, {"--calib", o.calib}, {"--scene", o.scene},
                          {"--out", o.out}, {"--poses", o.poses}, {"--timing", o.timing}},
                         {{"--tum", path}}, &error) ||
        !tum_staged[k].create(path, &error)) {
      err << error << "\n";
      return kExitBadInput;
    }
    if (!write_text_checked(tum_staged[k].temp(),
                       "# artrack " ARTRACK_VERSION ": camera trajectory in the frame of target " +
                           target + " (timestamp tx ty tz qx qy qz qw)\n" + text)) {
      err << "--tum " << path << ": cannot write (disk full?); no output written\n";
      return kExitFailure;
    }
    commit.push_back(&tum_staged[k++]);
    tum_files.push_back(path);
  }
  if (const int code = stopped()) return code;
  if (!commit_all(commit, &error)) {
    err << error << "\n";
    return kExitFailure;
  }
  if (o.report) {
    o.report->timing_json = report.dump(1);
    o.report->tum_files = tum_files;
  }
  err << "overlay: " << written << " frames (" << corrupt_frames.size() << " undecodable) in "
            << fmt(wall_s, "%.2f") << " s, "
            << fmt(static_cast<double>(written) / std::max(wall_s, 1e-9), "%.1f") << " fps -> "
            << o.out << ", " << o.poses << ", " << o.timing;
  for (const auto& f : tum_files) err << ", " << f;
  err << "\n";
  if (seen_frames == 0) {
    err << "overlay: no target was seen in any frame (check the scene's targets, the tag "
                 "family and the detector options)\n";
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace artrack::app
