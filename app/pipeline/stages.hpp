// The stages of the overlay pipeline, shared by `artrack overlay` (pipelined) and
// `artrack regress` (one frame at a time), named as timing.json names what they time:
// DetectStage (detect), OrderedPoseStage (pose: track::PoseStage over the frames in order) and
// RenderStage (render, then composite), and FrameRecord, the per-frame record that travels
// between them.
#pragma once

#include <cstdlib>
#include <deque>
#include <exception>
#include <functional>
#include <new>

#include <time.h>

#include <chrono>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "artrack/detect/blobs.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/detect/chessboard.hpp"
#include "artrack/detect/input_file.hpp"
#include "artrack/detect/tag_guide.hpp"
#include "artrack/render/composite.hpp"
#include "artrack/render/distortion_warp.hpp"
#include "artrack/render/gl_context.hpp"
#include "artrack/render/renderer.hpp"
#include "artrack/track/pose_stage.hpp"
#include "pipeline/scene.hpp"

namespace artrack::app {

using Clock = std::chrono::steady_clock;

inline double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// CPU time of the calling thread: with stages sharing two cores, wall time per stage counts
// the waiting too; the work bound is computed from CPU time.
inline double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}
inline double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

// Detection is the heaviest stage (~4.5 ms of ~8 ms per frame on the sample): two workers run
// it on consecutive frames, and the pose stage takes their results back in frame order.
inline constexpr int kDetectWorkers = 2;

// Per frame and stage. Detection runs in two places: the detect stage (tags, chessboards,
// blobs: stateless, on the detection workers) and the pose thread (the evidence that tracked
// targets search around their prediction: corners, edges). Both are reported as detection;
// they are kept apart here because they run on different threads (the throughput bound).
struct StageTimes {
  double decode = 0, detect = 0, detect_tracked = 0, pose = 0, render = 0, composite = 0,
         encode = 0;
};
inline constexpr const char* kStages[] = {"decode", "detect",    "pose",
                                          "render", "composite", "encode"};
inline double stage(const StageTimes& t, int i) {
  const double v[] = {t.decode, t.detect + t.detect_tracked, t.pose, t.render, t.composite,
                      t.encode};
  return v[i];
}

// One frame on its way through the stages: the decoded frame, what each stage made of it, and
// each stage's times.
struct FrameRecord {
  long seq = 0;  // position in the decoded stream (corrupt frames included), from 0
  long index = 0;
  double time_s = 0;
  bool corrupt = false;
  std::string corrupt_name, corrupt_reason;  // which frame, and why it is skipped
  cv::Mat frame;
  track::FrameDetections detections;        // detection's output, pose's input
  std::vector<int> tag_ids;                  // every tag of the family found, a target's or not
  std::vector<track::TargetResult> targets;  // pose's output, one row per target
  StageTimes times;  // wall clock per stage
  StageTimes cpu;    // thread CPU time per stage
  Clock::time_point started;
};

// Detection: stateless per frame, so several workers can run it on different frames.
class DetectStage {
 public:
  // guide: shared by the workers of a run (null: every frame scanned whole).
  DetectStage(const Scene& scene, std::unique_ptr<detect::AprilTagDetector> detector,
              detect::TagGuide* guide = nullptr)
      : scene_(scene), models_(scene.models()), detector_(std::move(detector)), guide_(guide) {
    for (const SceneTarget& target : scene.targets) {
      const detect::TargetModel& t = target.model;
      has_tags_ = has_tags_ || t.kind == detect::TargetModel::Kind::tags ||
                  t.kind == detect::TargetModel::Kind::tag_family;
      needs_gray_ = needs_gray_ || track::needs_gray_frame(t, target.tracking);
      whole_gray_ = whole_gray_ || t.kind == detect::TargetModel::Kind::chessboard ||
                    track::needs_frame_blobs(t, target.tracking);
    }
    whole_gray_ = whole_gray_ || needs_gray_;
  }
  void process(FrameRecord& w) {
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_ms();
    track::FrameDetections& d = w.detections;
    // Targets that search around their prediction take the grey frame with them (the pose
    // stage searches it); otherwise this worker's buffer, reused frame after frame. A grey
    // frame (the Python module's Tracker takes them) is read in place, never into gray_ (which
    // would then point at the caller's memory after the call).
    const bool grey_frame = w.frame.type() == CV_8UC1;
    cv::Mat grey_view;
    cv::Mat& gray = needs_gray_ ? d.gray : grey_frame ? grey_view : gray_;
    const detect::DetectionPlan plan =
        guide_ && has_tags_ ? guide_->plan(w.seq) : detect::DetectionPlan{};
    if (grey_frame) {
      gray = w.frame;
    } else if (plan.full || whole_gray_) {
      cv::cvtColor(w.frame, gray, cv::COLOR_BGR2GRAY);
    } else {  // only tags, searched in regions: only the regions are converted
      gray.create(w.frame.size(), CV_8UC1);
      for (const cv::Rect& r : plan.regions) {
        cv::Mat view = gray(r);
        cv::cvtColor(w.frame(r), view, cv::COLOR_BGR2GRAY);
      }
    }
    if (has_tags_) {
      // A tag cut by its region's edge is searched again around it (TagGuide::detect): its
      // pixels are converted then.
      const auto convert = [&](const cv::Rect& r) {
        if (grey_frame || plan.full || whole_gray_) return;
        cv::Mat view = gray(r);
        cv::cvtColor(w.frame(r), view, cv::COLOR_BGR2GRAY);
      };
      const auto tags = guide_ ? guide_->detect(*detector_, gray, plan, convert)
                               : detector_->detect(gray);
      if (guide_) guide_->record(w.seq, plan, tags);
      for (const auto& tag : tags) w.tag_ids.push_back(tag.id);
      d.found = detect::match_tags(models_, tags);
    }
    for (const SceneTarget& target : scene_.targets) {
      const detect::TargetModel& t = target.model;
      if (!track::needs_frame_blobs(t, target.tracking) || d.points.count(t.detector)) continue;
      detect::BlobOptions blobs;
      blobs.bright = t.detector == detect::TargetModel::PointDetector::bright_blobs;
      d.points[t.detector] = detect::detect_blobs(gray, blobs);
    }
    for (const detect::TargetModel& t : models_) {
      if (t.kind != detect::TargetModel::Kind::chessboard) continue;
      if (auto corners = detect::detect_chessboard(gray, t.cols, t.rows)) {
        detect::Correspondences c;
        c.target = t.name;
        c.model = &t;
        c.object = detect::chessboard_points(t);
        c.image_px = *corners;
        d.found.push_back(std::move(c));
      }
    }
    w.times.detect = ms_between(t0, Clock::now());
    w.cpu.detect = thread_cpu_ms() - c0;
  }
  // An undecodable frame: the frames planned from it scan whole.
  void skip(const FrameRecord& w) {
    if (guide_ && has_tags_) guide_->skip(w.seq);
  }

 private:
  const Scene& scene_;
  // The scene's target models: the correspondences found point into them.
  std::vector<detect::TargetModel> models_;
  std::unique_ptr<detect::AprilTagDetector> detector_;
  detect::TagGuide* guide_ = nullptr;
  cv::Mat gray_;
  bool has_tags_ = false, needs_gray_ = false;
  bool whole_gray_ = false;  // a target reads the whole grey frame (not tags alone)
};

// Pose: sequential, in frame order (track::PoseStage keeps each target's state; this stage feeds
// it the frames in order, times it and holds frames for look-ahead smoothing). The evidence
// that edge- and corner-tracked targets find around their prediction is searched here, and
// timed as detection.
class OrderedPoseStage {
 public:
  OrderedPoseStage(const Scene& scene, const detect::Calibration& calib,
                   double assumed_noise_px = 0,
                   const track::PoseFilterOptions* smoothing = nullptr)
      : models_(scene.models()),
        tracking_(scene.tracking()),
        pose_(models_, tracking_, calib.camera, assumed_noise_px, smoothing) {}

  // Smoothing that looks ahead (`--smooth-lag`) needs the frames after a frame before that
  // frame's smoothed pose is known: frames are poses in order, held `lag` frames (skipped ones
  // keep their place), and handed to `emit` in order with their final smoothed poses. Call
  // flush() after the last frame. Without look-ahead every frame is emitted at once.
  template <typename Emit>
  void push(FrameRecord&& w, Emit&& emit) {
    if (!w.corrupt) process(w);
    held_.push_back(std::move(w));
    while (static_cast<int>(held_.size()) > pose_.lag()) release(emit);
  }
  template <typename Emit>
  void flush(Emit&& emit) {
    while (!held_.empty()) release(emit);
  }

  // Set-up on the thread that will call push(), for frames of `frame` size (PoseStage::prepare).
  void prepare(cv::Size frame) { pose_.prepare(frame); }

  void process(FrameRecord& w) {
    const auto t1 = Clock::now();
    const double c1 = thread_cpu_ms();
    track::DetectionClock detection;
    w.detections.time_s = w.time_s;
    w.targets = pose_.process(w.detections, &detection);
    w.detections.gray.release();  // not needed downstream
    w.times.detect_tracked = detection.wall_ms;
    w.cpu.detect_tracked = detection.cpu_ms;
    w.times.pose = ms_between(t1, Clock::now()) - detection.wall_ms;
    w.cpu.pose = thread_cpu_ms() - c1 - detection.cpu_ms;
  }

 private:
  template <typename Emit>
  void release(Emit& emit) {
    FrameRecord w = std::move(held_.front());
    held_.pop_front();
    if (!w.corrupt) pose_.smooth_late(w.time_s, w.targets);
    emit(w);
  }
  // The scene's targets as the pose stage takes them (it keeps references: declared first).
  std::vector<detect::TargetModel> models_;
  std::vector<track::TrackingOptions> tracking_;
  track::PoseStage pose_;
  std::deque<FrameRecord> held_;
};

// Whether `bytes` more could be allocated now: a block that size is taken and given back
// untouched. Mesa does not check all of its allocations (OSMesaCreateContextAttribs crashed
// with SIGSEGV when the address space was nearly spent, glTexImage2D copies the texture):
// calls into it are preceded by this, so that a shortage is reported, not a crash.
inline bool memory_available(size_t bytes) {
  void* block = std::malloc(bytes);
  std::free(block);
  return block != nullptr;
}

// Rendering and compositing: owns the GL context, so it lives on one thread.
class RenderStage {
 public:
  // show_evidence: the edge points each edge-tracked pose rests on are marked on the frame.
  // enabled = false (`--no-video`): nothing is drawn and no GL context is made.
  RenderStage(const Scene& scene, const detect::Calibration& calib,
         render::GlBackend backend = render::GlBackend::osmesa, bool show_evidence = false,
         bool enabled = true)
      : scene_(scene), calib_(calib), backend_(backend), show_evidence_(show_evidence),
        enabled_(enabled) {}

  // False and `error` when the renderer cannot start or a texture cannot be read; false with
  // `error` "stopped" when `stop` turned true between two textures (a texture of 8192x8192
  // takes over a second to decode: a signal is not left waiting for all of them). An
  // allocation failure throws (std::bad_alloc, OpenCV's out-of-memory error, or a
  // std::runtime_error saying "out of memory" and naming the texture), for the stage that
  // called this to report.
  //
  // After start_init(), this waits for that thread and takes its result (its exception
  // rethrown here), and makes the context current on the calling thread.
  bool init(std::string* error, const std::function<bool()>& stop = {}) {
    if (early_.joinable()) {
      early_.join();
      if (early_exception_) std::rethrow_exception(early_exception_);
      if (!early_ok_) {
        *error = early_error_;
        return false;
      }
      if (enabled_ && !context_->make_current()) {
        *error = "cannot make the GL context current on the render thread";
        return false;
      }
      return true;
    }
    return init_here(error, stop);
  }

  // init() begun now on a thread of its own: the warp maps, the GL context, the textures and
  // the shaders' compilation (warm_up) then overlap what the caller does meanwhile (opening
  // the video, decoding and detecting the first frame) instead of delaying the first frame
  // (at 720p with distortion they were most of its 460-690 ms). init() later joins it. The
  // scene and calibration must stay as they are until then; `stop` is called from that thread.
  void start_init(std::function<bool()> stop) {
    if (early_.joinable()) return;
    early_ = std::thread([this, stop = std::move(stop)] {
      try {
        early_ok_ = init_here(&early_error_, stop);
        if (early_ok_ && context_) context_->release_current();  // taken by init()'s thread
      } catch (...) {
        early_exception_ = std::current_exception();
      }
    });
  }
  ~RenderStage() {
    if (early_.joinable()) early_.join();
  }
  RenderStage(const RenderStage&) = delete;
  RenderStage& operator=(const RenderStage&) = delete;

 private:
  bool init_here(std::string* error, const std::function<bool()>& stop) {
    if (!enabled_) {
      renderer_name_ = "none (no video)";
      return true;
    }
    // Pinhole rendering on a canvas that the distortion warp maps onto the raw frame.
    warp_ = std::make_unique<render::DistortionWarp>(calib_.camera, calib_.image_width,
                                                     calib_.image_height);
    // The context's own working memory (llvmpipe's, and the canvas's colour and depth).
    constexpr size_t kContextHeadroomBytes = size_t{64} << 20;
    if (!memory_available(kContextHeadroomBytes +
                          size_t{8} * warp_->render_width() * warp_->render_height()))
      throw std::runtime_error("out of memory for the GL context");
    context_ =
        render::create_context(backend_, warp_->render_width(), warp_->render_height(), error);
    if (!context_) return false;
    renderer_ = std::make_unique<render::Renderer>(*context_, warp_->render_camera());
    renderer_name_ = context_->renderer();  // while the context is current on this thread
    for (const auto& o : scene_.objects) {
      int id = -1;
      if (!o.texture_path.empty()) {
        auto it = texture_ids_.find(o.texture_path);
        if (it == texture_ids_.end()) {
          if (stop && stop()) {
            *error = "stopped";
            return false;
          }
          // Read as the scene's check read it (a file replaced since by a larger one is still
          // measured by its header first).
          std::string bytes, why;
          bool out_of_memory = false;
          const cv::Mat image =
              detect::read_regular_file(o.texture_path, detect::kMaxImageFileBytes, &bytes, &why)
                  ? detect::decode_image_checked(bytes, cv::IMREAD_COLOR, detect::kMaxTextureSide,
                                                 &why, &out_of_memory)
                  : cv::Mat();
          if (out_of_memory) throw std::runtime_error(o.texture_path + ": " + why);
          if (image.empty()) {
            *error = o.texture_path + ": cannot read the texture: " + why;
            return false;
          }
          bytes = std::string();
          // The RGBA copy add_texture makes, and the GL's own copy of it.
          if (!memory_available(size_t{8} * image.total()))
            throw std::runtime_error(o.texture_path + ": out of memory for the texture's GL copy");
          const int added = renderer_->add_texture(image);
          if (added < 0)  // the GL said GL_OUT_OF_MEMORY
            throw std::runtime_error(o.texture_path + ": out of memory in the GL for the texture");
          it = texture_ids_.emplace(o.texture_path, added).first;
        }
        id = it->second;
      }
      object_textures_.push_back(id);
    }
    warm_up();
    return true;
  }

  // llvmpipe compiles a shader variant for each state at its first draw (the boxes' faces,
  // their textured faces, the edges, the textured quads): 100-300 ms that fell on the first
  // frame. Each object is drawn once here, in front of the camera, and read back and warped as
  // a frame is. The next begin_frame() clears what this drew (drawn_regions), so no frame
  // shows it.
  void warm_up() {
    renderer_->begin_frame();
    for (size_t i = 0; i < scene_.objects.size(); ++i) {
      const VirtualObject& o = scene_.objects[i];
      const double extent = o.kind == VirtualObject::Kind::box
                                ? o.box.size.norm()
                                : std::hypot(o.width, o.height);
      const Pose ahead(Mat3::Identity(), Vec3(0, 0, 0.1 + 3 * std::max(extent, 1e-3)));
      draw(i, ahead);
    }
    const std::uint8_t* overlay = renderer_->finish();
    if (!warp_->identity())
      for (const cv::Rect& r : renderer_->drawn_regions())
        warp_->apply(overlay, warped_, warp_->output_region(r));
  }

  void draw(size_t i, const Pose& cam_from_object) {
    const VirtualObject& o = scene_.objects[i];
    if (o.kind == VirtualObject::Kind::box) {
      render::BoxStyle style = o.box;
      style.texture = object_textures_[i];
      renderer_->draw_box(cam_from_object, style);
    } else {
      const double w2 = o.width / 2, h2 = o.height / 2;
      renderer_->draw_textured_quad(
          cam_from_object,
          {Vec3(-w2, h2, 0), Vec3(w2, h2, 0), Vec3(w2, -h2, 0), Vec3(-w2, -h2, 0)},
          object_textures_[i], o.opacity);
    }
  }

 public:
  const std::string& renderer_name() const { return renderer_name_; }

  void process(FrameRecord& w) {
    if (!enabled_) return;
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_ms();
    renderer_->begin_frame();
    bool drew = false;
    for (size_t i = 0; i < scene_.objects.size(); ++i) {
      const VirtualObject& o = scene_.objects[i];
      for (const track::TargetResult& t : w.targets) {
        if (!t.ok() || t.track == track::TrackState::uncertain) continue;  // not vouched for
        const bool match = t.target == o.target || t.target.rfind(o.target + "/", 0) == 0;
        if (!match) continue;
        draw(i, t.shown_pose() * o.target_from_object);
        drew = true;
      }
    }
    const std::uint8_t* overlay = renderer_->finish();
    const auto t1 = Clock::now();
    const double c1 = thread_cpu_ms();
    w.times.render = ms_between(t0, t1);
    w.cpu.render = c1 - c0;
    if (drew) {
      // Only the part of the frame the drawing can reach is warped and composited (at 720p
      // with distortion the whole frame cost 4.4 ms a frame).
      // Each object's region on its own (the space between objects left out); their images
      // through the lens merged where they overlap, so that no pixel is composited twice.
      std::vector<cv::Rect> regions;
      for (const cv::Rect& r : renderer_->drawn_regions())
        regions.push_back(warp_->output_region(r));
      for (const cv::Rect& region : render::merge_overlapping(std::move(regions))) {
        if (warp_->identity()) {
          render::composite(w.frame, overlay, region);
        } else {
          warp_->apply(overlay, warped_, region);
          render::composite(w.frame, warped_.ptr<std::uint8_t>(0), region);
        }
      }
    }
    if (show_evidence_)
      for (const track::TargetResult& t : w.targets)
        for (const cv::Point2d& p : t.evidence_px)
          cv::circle(w.frame, cv::Point(static_cast<int>(std::lround(p.x * 4)),
                                        static_cast<int>(std::lround(p.y * 4))),
                     4, cv::Scalar(255, 80, 0), 1, cv::LINE_AA, 2);  // 1 px, sub-pixel placed
    w.times.composite = ms_between(t1, Clock::now());
    w.cpu.composite = thread_cpu_ms() - c1;
  }

 private:
  const Scene& scene_;
  const detect::Calibration& calib_;
  render::GlBackend backend_;
  bool show_evidence_ = false;
  bool enabled_ = true;
  std::unique_ptr<render::DistortionWarp> warp_;
  std::unique_ptr<render::OffscreenContext> context_;
  std::unique_ptr<render::Renderer> renderer_;
  cv::Mat warped_;
  std::map<std::string, int> texture_ids_;
  std::vector<int> object_textures_;
  std::string renderer_name_;
  // start_init()'s thread and what it left for init().
  std::thread early_;
  bool early_ok_ = false;
  std::string early_error_;
  std::exception_ptr early_exception_;
};

}  // namespace artrack::app
