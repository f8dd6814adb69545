// The stages of the overlay pipeline, shared by `artrack overlay` (pipelined) and
// `artrack regress` (one frame at a time): detection, pose (tracking state), rendering and
// compositing, and the per-frame record that travels between them.
#pragma once

#include <time.h>

#include <chrono>
#include <map>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "artrack/core/correspondence.hpp"
#include "artrack/core/metrics.hpp"
#include "artrack/core/npl.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/detect/blobs.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/detect/chessboard.hpp"
#include "artrack/render/composite.hpp"
#include "artrack/render/distortion_warp.hpp"
#include "artrack/render/gl_context.hpp"
#include "artrack/render/renderer.hpp"
#include "object_tracker.hpp"
#include "scene.hpp"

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

// When the two planar minima explain the image about equally well (residual ratio below
// this), the one closer to the previous frame's pose is taken.
inline constexpr double kAmbiguityResidualRatio = 1.5;

struct StageTimes {
  double decode = 0, detect = 0, pose = 0, render = 0, composite = 0, encode = 0;
};
inline constexpr const char* kStages[] = {"decode", "detect",    "pose",
                                          "render", "composite", "encode"};
inline double stage(const StageTimes& t, int i) {
  const double v[] = {t.decode, t.detect, t.pose, t.render, t.composite, t.encode};
  return v[i];
}

struct TargetResult {
  std::string target;
  std::string status = "not_seen";
  std::string method;
  Pose cam_from_target;
  double rms_px = kNaN;
  int points = 0;
  double predicted_error = kNaN;  // NPL's bound at the assumed noise (point targets), or NaN
  std::vector<cv::Point2d> evidence_px;  // edge points the pose rests on (edge-tracked targets)
  bool ok() const { return status == "ok"; }
};

struct Work {
  long seq = 0;  // position in the decoded stream (corrupt frames included)
  long index = 0;
  double time_s = 0;
  bool corrupt = false;
  std::string corrupt_name, corrupt_reason;  // which frame, and why it is skipped
  cv::Mat frame;
  std::vector<detect::Correspondences> found;  // detection's output, pose's input
  // Unlabeled points for corner_object targets, by detector (corners, bright or dark blobs).
  std::map<detect::TargetModel::PointDetector, std::vector<cv::Point2d>> points;
  // The grey frame, for corner_object targets that track edges (searched by the pose stage).
  cv::Mat gray;
  std::vector<TargetResult> targets;
  StageTimes times;  // wall clock per stage
  StageTimes cpu;    // thread CPU time per stage
  Clock::time_point started;
};

// Detection: stateless per frame, so several workers can run it on different frames.
class DetectStage {
 public:
  DetectStage(const Scene& scene, std::unique_ptr<detect::AprilTagDetector> detector)
      : scene_(scene), detector_(std::move(detector)) {
    for (const auto& t : scene.targets) {
      has_tags_ = has_tags_ || t.kind == detect::TargetModel::Kind::tags ||
                  t.kind == detect::TargetModel::Kind::tag_family;
    }
  }
  void process(Work& w) {
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_ms();
    cv::cvtColor(w.frame, gray_, cv::COLOR_BGR2GRAY);
    if (has_tags_) w.found = detect::match_tags(scene_.targets, detector_->detect(gray_));
    for (const auto& t : scene_.targets) {
      using D = detect::TargetModel::PointDetector;
      // Edges and corners are searched by the pose stage around the predicted object, in the
      // grey frame (gray_ is this worker's buffer, reused by the next frame: a copy).
      if (t.kind == detect::TargetModel::Kind::corner_object &&
          (t.edges != detect::TargetModel::Edges::none ||
           (t.use_points && t.detector == D::corners)) &&
          w.gray.empty())
        w.gray = gray_.clone();
      if (t.kind != detect::TargetModel::Kind::corner_object || !t.use_points ||
          t.detector == D::corners || w.points.count(t.detector))
        continue;
      detect::BlobOptions blobs;
      blobs.bright = t.detector == D::bright_blobs;
      w.points[t.detector] = detect::detect_blobs(gray_, blobs);
    }
    for (const auto& t : scene_.targets) {
      if (t.kind != detect::TargetModel::Kind::chessboard) continue;
      if (auto corners = detect::detect_chessboard(gray_, t.cols, t.rows)) {
        detect::Correspondences c;
        c.target = t.name;
        c.model = &t;
        c.object = detect::chessboard_points(t);
        c.image_px = *corners;
        w.found.push_back(std::move(c));
      }
    }
    w.times.detect = ms_between(t0, Clock::now());
    w.cpu.detect = thread_cpu_ms() - c0;
  }

 private:
  const Scene& scene_;
  std::unique_ptr<detect::AprilTagDetector> detector_;
  cv::Mat gray_;
  bool has_tags_ = false;
};

// Pose: sequential, in frame order (it keeps each target's previous pose).
class Tracker {
 public:
  // assumed_noise_px > 0: the NPL error prediction (paper 000 sec. 3.2) per point target and
  // frame, from this image noise.
  Tracker(const Scene& scene, const detect::Calibration& calib, double assumed_noise_px = 0)
      : scene_(scene), calib_(calib), assumed_noise_px_(assumed_noise_px) {
    k_ = detect::camera_matrix(calib.camera);
    dist_ = detect::distortion_vector(calib.camera);
  }

  void process(Work& w) {
    const auto t1 = Clock::now();
    const double c1 = thread_cpu_ms();
    // One row per target; tag_family targets give one per detected id, or one not_seen row.
    std::map<std::string, bool> seen;
    for (const auto& c : w.found) {
      w.targets.push_back(solve_target(c));
      seen[c.model->name] = true;
    }
    for (const auto& t : scene_.targets)
      if (t.kind == detect::TargetModel::Kind::corner_object) {
        w.targets.push_back(track_object(t, w));
        seen[t.name] = true;
      }
    for (const auto& t : scene_.targets)
      if (!seen.count(t.name)) {
        TargetResult r;
        r.target = t.name;
        w.targets.push_back(r);
        if (t.kind != detect::TargetModel::Kind::tag_family) previous_.erase(t.name);
      }
    w.times.pose = ms_between(t1, Clock::now());
    w.cpu.pose = thread_cpu_ms() - c1;
  }

 private:
  TargetResult track_object(const detect::TargetModel& t, const Work& w) {
    auto it = objects_.find(t.name);
    if (it == objects_.end())
      it = objects_
               .emplace(t.name,
                        std::make_unique<ObjectTracker>(t, calib_.camera, assumed_noise_px_))
               .first;
    const auto points = w.points.find(t.detector);
    static const std::vector<cv::Point2d> none;
    const ObjectTrack o = it->second->track(points != w.points.end() ? points->second : none,
                                            w.gray.empty() ? nullptr : &w.gray);
    TargetResult r;
    r.target = t.name;
    r.status = o.status;
    r.method = o.method;
    r.points = o.points;
    if (o.status == "ok") {
      r.cam_from_target = o.cam_from_target;
      r.rms_px = o.rms_px;
      r.predicted_error = o.predicted_error;
      for (const auto& e : o.edges) r.evidence_px.insert(r.evidence_px.end(), e.points.begin(), e.points.end());
    }
    return r;
  }

  TargetResult solve_target(const detect::Correspondences& c) {
    TargetResult r;
    r.target = c.target;
    r.points = static_cast<int>(c.object.size());
    std::vector<cv::Point2d> undistorted;
    cv::undistortPoints(c.image_px, undistorted, k_, dist_);  // normalized coordinates
    std::vector<Vec2> image(undistorted.size());
    for (size_t i = 0; i < image.size(); ++i) image[i] = Vec2(undistorted[i].x, undistorted[i].y);
    const auto prev = previous_.find(c.target);
    SolveOptions options;
    if (prev != previous_.end()) options.posit.warm_start = &prev->second;  // sec. 7
    const SolveResult solved = solve(Method::automatic, c.object, image, options);
    PoseResult chosen = solved.best;
    if (solved.alternative && prev != previous_.end() && solved.alternative->ok() &&
        solved.alternative->residual_rms < kAmbiguityResidualRatio * chosen.residual_rms) {
      // Residuals do not decide: continuity with the previous frame does.
      const Mat3& before = prev->second.rotation;
      if (rotation_error_rad(before, solved.alternative->cam_from_object.rotation) <
          rotation_error_rad(before, chosen.cam_from_object.rotation))
        chosen = *solved.alternative;
    }
    r.status = std::string(to_string(chosen.status));
    r.method = std::string(to_string(solved.method_used));
    if (chosen.ok()) {
      r.cam_from_target = chosen.cam_from_object;
      std::vector<Vec2> pixels(c.image_px.size());
      for (size_t i = 0; i < pixels.size(); ++i) pixels[i] = Vec2(c.image_px[i].x, c.image_px[i].y);
      r.rms_px = reprojection_rms_px(calib_.camera, chosen.cam_from_object, c.object, pixels);
      previous_[c.target] = chosen.cam_from_object;
      if (assumed_noise_px_ > 0 && c.object.size() >= 4) {
        // What NPL's linear solution on these points would be off by at this noise: the
        // geometry's conditioning, frame by frame (a few tens of microseconds for <= 8 points).
        NplOptions npl_options;
        npl_options.assumed_noise =
            assumed_noise_px_ / std::sqrt(calib_.camera.fx * calib_.camera.fy);
        r.predicted_error = npl(c.object, image, npl_options).predicted_error;
      }
    } else {
      previous_.erase(c.target);
    }
    return r;
  }

  const Scene& scene_;
  const detect::Calibration& calib_;
  double assumed_noise_px_ = 0;
  cv::Mat k_, dist_;
  std::map<std::string, Pose> previous_;
  std::map<std::string, std::unique_ptr<ObjectTracker>> objects_;  // corner_object targets
};

// Rendering and compositing: owns the GL context, so it lives on one thread.
class Drawer {
 public:
  // show_evidence: the edge points each edge-tracked pose rests on are marked on the frame.
  Drawer(const Scene& scene, const detect::Calibration& calib,
         render::GlBackend backend = render::GlBackend::osmesa, bool show_evidence = false)
      : scene_(scene), calib_(calib), backend_(backend), show_evidence_(show_evidence) {}

  bool init(std::string* error) {
    // Pinhole rendering on a canvas that the distortion warp maps onto the raw frame.
    warp_ = std::make_unique<render::DistortionWarp>(calib_.camera, calib_.image_width,
                                                     calib_.image_height);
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
          const cv::Mat image = cv::imread(o.texture_path, cv::IMREAD_COLOR);
          if (image.empty()) {
            *error = o.texture_path + ": cannot decode the texture";
            return false;
          }
          it = texture_ids_.emplace(o.texture_path, renderer_->add_texture(image)).first;
        }
        id = it->second;
      }
      object_textures_.push_back(id);
    }
    return true;
  }
  const std::string& renderer_name() const { return renderer_name_; }

  void process(Work& w) {
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_ms();
    renderer_->begin_frame();
    bool drew = false;
    for (size_t i = 0; i < scene_.objects.size(); ++i) {
      const VirtualObject& o = scene_.objects[i];
      for (const TargetResult& t : w.targets) {
        if (!t.ok()) continue;
        const bool match = t.target == o.target || t.target.rfind(o.target + "/", 0) == 0;
        if (!match) continue;
        const Pose cam_from_object = t.cam_from_target * o.target_from_object;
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
        drew = true;
      }
    }
    const std::uint8_t* overlay = renderer_->finish();
    const auto t1 = Clock::now();
    const double c1 = thread_cpu_ms();
    w.times.render = ms_between(t0, t1);
    w.cpu.render = c1 - c0;
    if (drew) {
      if (warp_->identity()) {
        render::composite(w.frame, overlay);
      } else {
        warp_->apply(overlay, warped_);
        render::composite(w.frame, warped_.ptr<std::uint8_t>(0));
      }
    }
    if (show_evidence_)
      for (const TargetResult& t : w.targets)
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
  std::unique_ptr<render::DistortionWarp> warp_;
  std::unique_ptr<render::OffscreenContext> context_;
  std::unique_ptr<render::Renderer> renderer_;
  cv::Mat warped_;
  std::map<std::string, int> texture_ids_;
  std::vector<int> object_textures_;
  std::string renderer_name_;
};

}  // namespace artrack::app
