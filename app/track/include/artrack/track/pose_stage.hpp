// The pose stage: one frame's detections in, one result per target out, in frame order. It
// holds the one per-target state (TargetState: the last poses for the prediction and the warm
// start, the planar choice's reference, acquisitions and losses) and the object trackers of
// corner_object targets.
//
// Tags and chessboards are solved from their correspondences (core's solve(), POSIT warm-started
// from the previous frame, DeMenthon & Davis 1995 sec. 7); of the planar two-fold ambiguity's two
// minima, the one closer to the previous frame's pose wins when the residuals do not decide.
// corner_object targets are tracked by ObjectTracker from their unlabeled points and edges.
#pragma once

#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"
#include "artrack/core/pose_covariance.hpp"
#include "artrack/detect/targets.hpp"
#include "artrack/track/object_tracker.hpp"
#include "artrack/track/tracking.hpp"

namespace artrack::track {

// When the two planar minima explain the image about equally well (residual ratio below
// this), the one closer to the previous frame's pose is taken.
inline constexpr double kAmbiguityResidualRatio = 1.5;

// The corner noise a pose's covariance assumes is never below this (pixels): a rendered
// clip's corners can fit to a few hundredths of a pixel, which no camera's detections do
// (as PoseFilterOptions::min_noise_px).
inline constexpr double kMinCovarianceNoisePx = 0.05;

// What detection found in one frame, for the pose stage.
struct FrameDetections {
  std::vector<detect::Correspondences> found;  // tags and chessboards, one entry per target
  // Unlabeled points found over the whole frame, by detector (bright or dark blobs).
  std::map<detect::TargetModel::PointDetector, std::vector<cv::Point2d>> points;
  // The grey frame, for targets that search around their prediction (edges; corners); empty
  // when no target needs it.
  cv::Mat gray;
  double time_s = 0;  // the frame's time (the pose filter's clock)
};

// One target's result in one frame (a row of poses.csv).
struct TargetResult {
  std::string target;  // the target's name, or "family/ID" for one tag of a tag_family target
  TargetStatus status = TargetStatus::not_seen;
  TrackMethod method = TrackMethod::none;
  Pose cam_from_target;  // when ok
  double rms_px = kNaN;
  int points = 0;
  double predicted_error = kNaN;  // NPL's / NLL's bound at the assumed noise, or NaN
  // Edge-tracked corner_object targets: the pose's evidence confidence, 0..1 (NaN elsewhere).
  double confidence = kNaN;
  TrackState track = TrackState::none;
  std::vector<cv::Point2d> evidence_px;  // edge points the pose rests on (edge-tracked targets)
  // corner_object targets: the whole frame was searched for the target this frame
  // (object_acquisition.hpp), the pose came from that search, and the search's time.
  bool searched = false, found_by_search = false, search_exhausted = false;
  // ... or the pose was found again from the target's keyframe (keyframe.hpp) instead.
  bool relocalized = false;
  bool uncertain = false;  // posed, but not vouched for (track "uncertain"; not drawn)
  double search_ms = 0;
  // Tags, boards and chessboards, when ok: the measured pose's first-order covariance (core/
  // pose_covariance.hpp: 6x6 over the rotation error as small angles about the camera's axes,
  // radians, then the translation error in scene units), at corner noise isotropic in pixels
  // (through the calibration's fx, fy and distortion). The noise, covariance_noise_px, is what
  // the target's residuals show over their 2N - 6 degrees of freedom, pooled over its frames
  // (a running mean over about 10 frames, this one included): a single tag's four corners
  // leave 2 degrees of freedom, so one frame's own estimate is exponentially distributed and
  // would make 1 frame in 20 twenty times too sure of itself. Never below
  // kMinCovarianceNoisePx. corner_object targets whose pose was fitted to edges: the same 6x6
  // from the edge points' distances to their projected model edges (edge_pose_covariance), at
  // the noise this frame's edge residual shows over its N - 6 degrees of freedom (not pooled:
  // an outline's dozens of points leave enough), never below kMinCovarianceNoisePx. NaN
  // elsewhere (corner_object targets posed from their corners alone).
  Mat6 covariance = Mat6::Constant(kNaN);
  double covariance_noise_px = kNaN;
  // With smoothing: the filtered pose (pose_filter.hpp) and what the filter did this frame.
  Pose smoothed;
  SmoothState smooth = SmoothState::none;
  bool ok() const { return status == TargetStatus::ok; }
  // The pose to draw with: the filtered one when there is one.
  const Pose& shown_pose() const { return smooth != SmoothState::none ? smoothed : cam_from_target; }
};

class PoseStage {
 public:
  // models and tracking (one per model, same order) must outlive the stage. assumed_noise_px
  // > 0: NPL's error prediction (Ansar & Daniilidis 2003 sec. 3.2) per point target and frame,
  // NLL's (sec. 3.1) per edge-tracked target, at this image noise.
  // smoothing: filter the poses of point targets (tags, boards, chessboards) over time; null:
  // off. corner_object targets are not filtered (their tracker predicts on its own).
  PoseStage(const std::vector<detect::TargetModel>& models,
            const std::vector<TrackingOptions>& tracking, const Camera& camera,
            double assumed_noise_px = 0, const PoseFilterOptions* smoothing = nullptr);
  PoseStage(const PoseStage&) = delete;
  PoseStage& operator=(const PoseStage&) = delete;

  // One row per target (tag_family targets: one per detected id, or one not_seen row), in this
  // order: tags and chessboards as detected, corner_objects, then the targets not seen.
  // `detection` (optional) receives the time spent finding image evidence around predictions.
  std::vector<TargetResult> process(const FrameDetections& frame,
                                    DetectionClock* detection = nullptr);

  // With smoothing that looks ahead (PoseFilterOptions::lag > 0): replaces the smoothed poses
  // of an earlier frame's rows (that frame's time) by the fixed-lag estimates, once the frames
  // after it have been processed. The pipeline holds each frame back `lag()` frames for this.
  void smooth_late(double time_s, std::vector<TargetResult>& rows) const;
  int lag() const { return smoothing_ ? smoothing_->lag : 0; }

  // Set-up on the tracking thread, for frames of `frame` size (ObjectTracker::prepare): the
  // corner_object trackers are made now rather than at their first frame.
  void prepare(cv::Size frame);

  // The state of a target (by row name), or null before its first row.
  const TargetState* state(const std::string& target) const;

 private:
  TargetResult solve_target(const detect::Correspondences& c, TargetState& state,
                            double time_s) const;
  void smooth(const detect::Correspondences& c, TargetState& state, double time_s,
              TargetResult& r) const;
  ObjectTracker& object_tracker(size_t index);  // made at its first use
  TargetResult track_object(size_t index, const FrameDetections& frame, TargetState& state,
                            DetectionClock* detection);

  const std::vector<detect::TargetModel>& models_;
  const std::vector<TrackingOptions>& tracking_;
  Camera camera_;
  double assumed_noise_px_ = 0;
  std::optional<PoseFilterOptions> smoothing_;
  std::map<std::string, TargetState> states_;
  std::map<std::string, std::unique_ptr<ObjectTracker>> objects_;  // corner_object targets
};

}  // namespace artrack::track
