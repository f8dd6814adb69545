#include "pipeline/overlay.hpp"

#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <opencv2/videoio.hpp>

#include "artrack/detect/calibration.hpp"
#include "artrack/detect/video_source.hpp"
#include "artrack/render/gl_context.hpp"
#include "pipeline/data_dir.hpp"
#include "pipeline/frame_source.hpp"
#include "pipeline/output_files.hpp"
#include "pipeline/overlay_parts.hpp"
#include "pipeline/reports.hpp"
#include "pipeline/runner.hpp"
#include "pipeline/scene.hpp"
#include "pipeline/stages.hpp"

namespace artrack::app {

namespace {

// Below this much free space in --out's folder, a video writer that will not open is put down
// to the disk, not the codec (FFmpeg's muxer writes its header at once).
constexpr double kMinFreeBytesToStart = 64 * 1024;

// OverlayOptions::queue_capacity: as given, or (0) about 32 MB of BGR frames a queue.
int queue_capacity(int requested, cv::Size frame) {
  if (requested > 0) return requested;
  constexpr double kQueueBytes = 32.0 * 1024 * 1024;
  const double frame_bytes = 3.0 * std::max(1, frame.area());
  return std::clamp(static_cast<int>(kQueueBytes / frame_bytes), 4, 16);
}

}  // namespace

namespace fs = std::filesystem;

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

// The files a run reads: its video, calibration and scene, and (once the scene is loaded)
// every file the scene reads, labelled by the scene's field.
std::vector<NamedPath> run_inputs(const OverlayOptions& o, const Scene* scene) {
  std::vector<NamedPath> in = {{"--video", o.video}, {"--calib", o.calib}, {"--scene", o.scene}};
  if (scene)
    for (const SceneFile& f : scene->files) in.push_back({o.scene + " " + f.field, f.path});
  return in;
}

bool OverlayOptions::is_valid(std::string* why) const {
  const auto fails = [why](const std::string& reason) {
    if (why) *why = reason;
    return false;
  };
  if (codec.size() != 4) return fails("--codec: must be a four-character code (mp4v, avc1, MJPG)");
  if (std::string guide_why; !guide.is_valid(&guide_why))
    return fails("--full-scan-every: " + guide_why.substr(guide_why.find(' ') + 1));
  if (!(tag_size >= 0 && tag_size <= 1e6))
    return fails("--tag-size: must be > 0 (the tag's black square, in the scene's unit)");
  if (tag_size > 0 && !scene.empty())
    return fails("--tag-size and --scene: give one of them (--tag-size stands for a scene)");
  if (!(progress_every_s >= 0 && progress_every_s <= 86400))
    return fails("--progress-every: must be 0..86400 seconds");
  if (smooth_lag < 0 || smooth_lag > 30) return fails("--smooth-lag: must be 0..30 frames");
  return true;
}

// 1. The options alone, before any file is read or written.
int check_options(const OverlayOptions& o, std::ostream& err) {
  if (std::string why; !o.is_valid(&why)) {
    err << why << "\n";
    return kExitBadInput;
  }
  if (!o.tum.empty() && fs::is_directory(o.tum)) {
    err << "--tum: " << o.tum << " is a folder; give a file name\n";
    return kExitBadInput;
  }
  std::string error;
  if (!check_run_paths(run_inputs(o, nullptr),
                       {{"--out", o.out}, {"--poses", o.poses}, {"--timing", o.timing},
                        {"--tum", o.tum}},
                       &error)) {
    err << error << "\n";
    return kExitBadInput;
  }
  return 0;
}

// 128 + the signal, with one line, when SIGINT / SIGTERM came before the frames began; else 0.
// Checked between the loading steps: a signal two seconds into a long load was ignored until
// the load ended.
int stopped_while_loading(const OverlayOptions& o, std::ostream& err) {
  const int sig = o.stop_signal ? o.stop_signal->load() : 0;
  if (sig == 0) return 0;
  err << "overlay: stopped by " << (sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "a signal")
      << " while reading the inputs; no output written\n";
  return 128 + sig;
}

int open_inputs(const OverlayOptions& o, std::ostream& err, Inputs* in,
                const std::function<void()>& loaded) {
  std::string error;
  in->calib = detect::load_calibration(o.calib, &error);
  if (!in->calib) {
    err << error << "\n";
    return kExitBadInput;
  }
  if (const int code = stopped_while_loading(o, err)) return code;
  SceneLoad load;
  load.stop = [&] { return o.stop_signal && o.stop_signal->load() != 0; };
  in->scene = o.tag_size > 0 ? std::optional<Scene>(tag_family_scene(o.detector.family, o.tag_size))
                            : load_scene(o.scene, &error, &load);
  if (!in->scene) {
    if (const int code = stopped_while_loading(o, err)) return code;
    err << error << "\n";
    return load.out_of_memory ? kExitFailure : kExitBadInput;
  }
  if (const int code = stopped_while_loading(o, err)) return code;
  // The scene's own inputs (models, their includes, textures) are inputs of the run too: an
  // output naming one would replace it (--poses m.cao left the model holding CSV).
  if (!check_run_paths(run_inputs(o, &*in->scene),
                       {{"--out", o.out}, {"--poses", o.poses}, {"--timing", o.timing},
                        {"--tum", o.tum}},
                       &error)) {
    err << error << "\n";
    return kExitBadInput;
  }
  if (loaded) loaded();
  // One detector per detection worker (a libapriltag detector serves one call at a time).
  for (int i = 0; i < (o.pipelined ? kDetectWorkers : 1); ++i) {
    in->detectors.push_back(detect::AprilTagDetector::create(o.detector, &error));
    if (!in->detectors.back()) {
      err << "detector options: " << error << "\n";
      return kExitBadInput;
    }
  }
  if (const int code = stopped_while_loading(o, err)) return code;
  in->source = detect::open_video_source(o.video, &error);
  if (!in->source) {
    err << error << "\n";
    return kExitBadInput;
  }
  if (const int code = stopped_while_loading(o, err)) return code;
  // A range past the end, refused before decoding the whole video when the source can tell
  // its length (an image list exactly; a container from its header).
  const long hint = in->source->frame_count_hint();
  if (hint > 0 && o.first_frame >= hint) {
    err << "--frames: START " << o.first_frame << " is past the end of " << o.video << " ("
        << hint << " frames)\n";
    return kExitBadInput;
  }
  // The first decodable frame fixes the size; it must match the calibration.
  for (long index = 0;; ++index) {
    if (const int code = stopped_while_loading(o, err)) return code;
    const detect::ReadStatus s = in->source->read(in->first);
    if (s == detect::ReadStatus::end) {
      err << o.video << ": no decodable frame\n";
      return kExitBadInput;
    }
    if (s == detect::ReadStatus::frame) break;
    in->undecodable_before.emplace_back(index, in->source->current_name());
  }
  if (in->first.cols != in->calib->image_width || in->first.rows != in->calib->image_height) {
    err << o.calib << ": image_width x image_height " << in->calib->image_width << "x"
        << in->calib->image_height << " does not match the video's " << in->first.cols << "x"
        << in->first.rows << " (" << o.video << ")\n";
    return kExitBadInput;
  }
  for (const auto& [t, tracking] : in->scene->targets)
    if ((t.kind == detect::TargetModel::Kind::tags ||
         t.kind == detect::TargetModel::Kind::tag_family) &&
        t.family != o.detector.family) {
      err << o.scene << ": target " << t.name << " uses tag family " << t.family
          << " but the detector looks for " << o.detector.family << " (--family)\n";
      return kExitBadInput;
    }
  return 0;
}

int open_outputs(const OverlayOptions& o, double fps, cv::Size size, std::ostream& err,
                 Outputs* out) {
  std::string error;
  for (auto [file, path, label] : {std::tuple{&out->video, &o.out, "--out"},
                                   {&out->poses, &o.poses, "--poses"},
                                   {&out->timing, &o.timing, "--timing"}})
    if (!path->empty() && !file->create(*path, &error)) {
      err << label << " " << error << "\n";
      return kExitBadInput;
    }
  if (o.write_video) out->writer.open(out->video.temp(), cv::CAP_FFMPEG,
                   cv::VideoWriter::fourcc(o.codec[0], o.codec[1], o.codec[2], o.codec[3]), fps,
                   size);
  if (o.write_video && !out->writer.isOpened()) {
    // OpenCV says nothing of why; a folder with no space left is the likeliest failure that
    // is not the codec's, and a failure of the machine (exit 1, worth a retry), not bad input.
    struct statvfs fs_info {};
    const std::string folder = fs::path(o.out).parent_path().empty()
                                   ? std::string(".")
                                   : fs::path(o.out).parent_path().string();
    if (::statvfs(folder.c_str(), &fs_info) == 0 &&
        static_cast<double>(fs_info.f_bavail) * static_cast<double>(fs_info.f_bsize) <
            kMinFreeBytesToStart) {
      err << "--out " << o.out << ": no space left on " << folder
          << " (the video writer cannot start)\n";
      return kExitFailure;
    }
    err << "--out " << o.out << ": the video writer does not take codec " << o.codec
        << " for this container (try mp4v for .mp4, MJPG for .avi)\n";
    return kExitBadInput;
  }
  out->pose_log.open(out->poses.temp(), std::ios::trunc);
  if (!out->pose_log) {
    err << "--poses " << o.poses << ": cannot open for writing\n";
    return kExitBadInput;
  }
  out->pose_log << PoseLog::header(o.smooth, o.covariance);
  return 0;
}

int write_outputs(const OverlayOptions& o, const Scene& scene, Outputs& out, FrameSink& sink,
                  const RunFacts& facts, std::ostream& err) {
  // Every write is checked: the pose log's stream, and the video by reading back its frame
  // count (VideoWriter::write reports nothing; a full disk leaves a truncated container).
  if (!out.pose_log) {
    err << "--poses " << o.poses << ": cannot write (disk full?); no output written\n";
    return kExitFailure;
  }
  if (sink.written > 0 && o.write_video) {
    cv::VideoCapture check(out.video.temp(), cv::CAP_FFMPEG);
    const double frames_in_file = check.isOpened() ? check.get(cv::CAP_PROP_FRAME_COUNT) : -1;
    if (!(frames_in_file > 0) ||
        std::abs(frames_in_file - static_cast<double>(sink.written)) > 1) {
      err << "--out " << o.out << ": the video could not be written completely ("
          << (frames_in_file > 0 ? std::to_string(static_cast<long>(frames_in_file)) : "no")
          << " of " << sink.written << " frames readable; disk full?); no output written\n";
      return kExitFailure;
    }
  }
  sink.end_progress();
  const std::string report = sink.timing.text(facts);
  if (sink.written == 0) {
    err << o.video << ": no frame in the requested range\n";
    return kExitBadInput;
  }
  if (!write_text_checked(out.timing.temp(), report + "\n")) {
    err << "--timing " << o.timing << ": cannot write (disk full?); no output written\n";
    return kExitFailure;
  }
  // TUM trajectories: one per target, kept in memory and written with the other outputs.
  const bool single_target = scene.targets.size() == 1 &&
                             scene.targets[0].model.kind != detect::TargetModel::Kind::tag_family;
  std::vector<StagedFile> tum_staged(sink.tum.lines().size());
  std::vector<StagedFile*> commit = {&out.poses, &out.timing};
  if (o.write_video) commit.push_back(&out.video);
  std::vector<std::string> tum_files;
  size_t k = 0;
  std::string error;
  for (const auto& [target, lines] : sink.tum.lines()) {
    const std::string path = tum_path(o.tum, target, single_target);
    std::vector<NamedPath> taken = run_inputs(o, &scene);
    for (const NamedPath& p : std::vector<NamedPath>{
             {"--out", o.out}, {"--poses", o.poses}, {"--timing", o.timing}})
      taken.push_back(p);
    if (!check_run_paths(taken, {{"--tum", path}}, &error) ||
        !tum_staged[k].create(path, &error)) {
      err << error << "\n";
      return kExitBadInput;
    }
    if (!write_text_checked(tum_staged[k].temp(), TumLog::text(target, lines))) {
      err << "--tum " << path << ": cannot write (disk full?); no output written\n";
      return kExitFailure;
    }
    commit.push_back(&tum_staged[k++]);
    tum_files.push_back(path);
  }
  if (const int code = sink.stopped()) return code;
  if (!commit_all(commit, &error)) {
    err << error << "\n";
    return kExitFailure;
  }
  if (o.report) {
    o.report->timing_json = report;
    o.report->tum_files = tum_files;
  }
  err << "overlay: " << sink.written << " frames (" << sink.timing.skipped()
      << " undecodable) in " << format_number(facts.wall_s, "%.2f") << " s, "
      << format_number(static_cast<double>(sink.written) / std::max(facts.wall_s, 1e-9), "%.1f")
      << " fps -> " << (o.write_video ? o.out + ", " : "") << o.poses << ", " << o.timing;
  for (const auto& f : tum_files) err << ", " << f;
  err << "\n";
  return 0;
}

// "No target seen", with what was seen instead: the ids of the tags found (the commonest
// mistake is a scene naming other ids, or other sizes of board, than the print), and the ids
// the scene's tag targets wait for.
std::string no_target_message(const OverlayOptions& o, const Scene& scene,
                              const std::map<int, long>& tag_frames) {
  std::string m = "overlay: no target was seen in any frame; ";
  const auto list = [](const std::vector<std::string>& items) {
    std::string s;
    for (size_t i = 0; i < items.size(); ++i) s += (i ? ", " : "") + items[i];
    return s;
  };
  if (tag_frames.empty()) {
    m += "no " + o.detector.family + " tag was found either";
  } else {
    std::vector<std::string> seen;
    for (const auto& [id, frames] : tag_frames)
      seen.push_back(std::to_string(id) + " (" + std::to_string(frames) + " frames)");
    m += o.detector.family + " tags found: " + list(seen);
  }
  std::vector<std::string> wanted;
  for (const auto& [t, tracking] : scene.targets)
    if (t.kind == detect::TargetModel::Kind::tags) {
      std::vector<std::string> ids;
      for (const auto& tag : t.tags) ids.push_back(std::to_string(tag.id));
      wanted.push_back(t.name + " " + list(ids));
    }
  if (!wanted.empty()) m += "; the scene's tag targets are " + list(wanted);
  return m + " (check the scene's ids, the tag family (--family) and the detector options)";
}

int run_overlay(const OverlayOptions& options_in) {
  OverlayOptions o = options_in;
  std::ostream& err = o.log ? *o.log : std::cerr;
  const std::string data = o.data_dir.empty() ? source_data_dir() : o.data_dir;
  if (o.video.empty()) o.video = data + "/sample/sample.mp4";
  if (o.calib.empty()) o.calib = data + "/sample/calib.yml";
  if (o.scene.empty() && o.tag_size <= 0) o.scene = data + "/sample/scene.json";
  if (!o.write_video) o.out.clear();  // nothing is written there: no path to check or take
  if (const int code = check_options(o, err)) return code;
  if (const int code = stopped_while_loading(o, err)) return code;

  // llvmpipe's own render threads compete with the pipeline's stages for the two cores; with
  // none (rendering on the render stage's thread) the whole pipeline ran faster here
  // (BENCHMARKS.md). A value the user set is kept. Set before any GL context is made.
  setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
  Inputs in;
  // The renderer (warp maps, GL context, textures, shader compilation) starts on a thread of
  // its own as soon as the scene and calibration are loaded, while the video is opened and its
  // first frame decoded and detected: the first frame no longer waits for it (BENCHMARKS.md,
  // "What each change bought").
  std::optional<RenderStage> render_stage;
  const auto start_renderer = [&] {
    render_stage.emplace(*in.scene, *in.calib, o.gl_backend, o.draw_evidence, o.write_video);
    render_stage->start_init([&o] { return o.stop_signal && o.stop_signal->load() != 0; });
  };
  if (const int code = open_inputs(o, err, &in, start_renderer)) return code;
  track::PoseFilterOptions smoothing;
  smoothing.lag = o.smooth_lag;
  OrderedPoseStage pose_stage(*in.scene, *in.calib, o.assumed_noise_px,
                              o.smooth ? &smoothing : nullptr);
  Stages stages{{}, pose_stage, *render_stage};
  // The plan for frame f comes from frame f - kDetectWorkers in both modes, so a sequential
  // run makes the pipelined run's plans (tag_guide.hpp).
  detect::TagGuide guide(o.guide, in.first.size(), kDetectWorkers, o.detector.quad_decimate);
  // Every tag of every target seen is searched where the target's pose in the plan's base
  // frame puts it, hidden ones included (a tag coming out from behind an occluder).
  guide.set_predictor([targets = in.scene->models(), camera = in.calib->camera](
                          const std::vector<detect::TagDetection>& found) {
    return detect::predict_tag_quads(targets, camera, found);
  });
  for (auto& detector : in.detectors)
    stages.detect.emplace_back(*in.scene, std::move(detector), &guide);
  FrameSource frames(*in.source, in.first, std::move(in.undecodable_before), o.first_frame,
                     o.last_frame);

  if (const int code = stopped_while_loading(o, err)) return code;
  Outputs out;
  if (const int code = open_outputs(o, frames.fps(), frames.size(), err, &out)) return code;
  const long hint = in.source->frame_count_hint();
  const long expected =
      hint > 0 ? std::min(hint, o.last_frame < 0 ? hint : o.last_frame) - o.first_frame : -1;
  FrameSink sink(o, out, expected, hint, err);
  const double run_cpu_start = process_cpu_ms();
  const RunControl control{o.pipelined, queue_capacity(o.queue_capacity, frames.size()),
                           [&] { return sink.stop_requested(); }};
  std::string failure;
  const bool ran = run_stages(stages, frames, control, [&](FrameRecord& w) { sink(w); }, &failure);
  out.writer.release();
  // A stop that came while the renderer started (between two textures) ended the stages: it
  // is the signal's exit, not a failure.
  if (!ran && sink.stop_requested()) return sink.stopped();
  if (!ran) {
    // A stage's exception comes worded ("overlay: decoding failed: out of memory").
    err << (failure.rfind("overlay: ", 0) == 0 ? "" : "render: ") << failure << "\n";
    return kExitFailure;
  }
  out.pose_log.flush();
  out.pose_log.close();
  if (const int code = sink.stopped()) return code;

  RunFacts facts;
  facts.wall_s = ms_between(sink.run_start, Clock::now()) / 1000;
  facts.process_cpu_ms = process_cpu_ms() - run_cpu_start;
  facts.pipelined = o.pipelined;
  facts.detect_workers = static_cast<int>(stages.detect.size());
  facts.renderer = render_stage->renderer_name();
  facts.gl_backend = render::to_string(o.gl_backend);
  facts.video = o.video;
  facts.fps = frames.fps();
  facts.width = in.first.cols;
  facts.height = in.first.rows;
  facts.detector = o.detector;
  facts.guide = o.guide;
  facts.guided_frames = guide.guided_frames();
  facts.full_scans = guide.full_scans();
  facts.full_scan_reasons = guide.full_scans_by_reason();
  if (const int code = write_outputs(o, *in.scene, out, sink, facts, err)) return code;
  if (sink.seen_frames == 0) {
    err << no_target_message(o, *in.scene, sink.tag_frames) << "\n";
    return kExitNoTarget;
  }
  return kExitOk;
}

}  // namespace artrack::app
