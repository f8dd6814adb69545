#include "artrack/track/pose_stage.hpp"

#include <cmath>

#include "artrack/core/metrics.hpp"
#include "artrack/core/npl.hpp"
#include "artrack/core/pose_covariance.hpp"
#include "artrack/core/solve.hpp"

namespace artrack::track {

PoseStage::PoseStage(const std::vector<detect::TargetModel>& models,
                     const std::vector<TrackingOptions>& tracking, const Camera& camera,
                     double assumed_noise_px, const PoseFilterOptions* smoothing)
    : models_(models), tracking_(tracking), camera_(camera), assumed_noise_px_(assumed_noise_px) {
  if (smoothing) smoothing_ = *smoothing;
}

const TargetState* PoseStage::state(const std::string& target) const {
  const auto it = states_.find(target);
  return it == states_.end() ? nullptr : &it->second;
}

std::vector<TargetResult> PoseStage::process(const FrameDetections& frame,
                                             DetectionClock* detection) {
  std::vector<TargetResult> rows;
  std::map<std::string, bool> seen;
  for (const auto& c : frame.found) {
    rows.push_back(solve_target(c, states_[c.target], frame.time_s));
    seen[c.model->name] = true;
  }
  for (size_t i = 0; i < models_.size(); ++i)
    if (models_[i].kind == detect::TargetModel::Kind::corner_object) {
      rows.push_back(track_object(i, frame, states_[models_[i].name], detection));
      seen[models_[i].name] = true;
    }
  for (const auto& t : models_)
    if (!seen.count(t.name)) {
      TargetResult r;
      r.target = t.name;
      TargetState& state = states_[t.name];
      // A tag_family target's ids keep their own states (the family's row has no pose).
      if (t.kind != detect::TargetModel::Kind::tag_family) state.last.reset();
      rows.push_back(r);
    }
  for (TargetResult& r : rows) r.track = states_[r.target].record(r.ok(), r.uncertain);
  return rows;
}

ObjectTracker& PoseStage::object_tracker(size_t index) {
  const detect::TargetModel& t = models_[index];
  auto it = objects_.find(t.name);
  if (it == objects_.end())
    it = objects_
             .emplace(t.name, std::make_unique<ObjectTracker>(t, tracking_.at(index), camera_,
                                                              assumed_noise_px_))
             .first;
  return *it->second;
}

void PoseStage::prepare(cv::Size frame) {
  for (size_t k = 0; k < models_.size(); ++k)
    if (models_[k].kind == detect::TargetModel::Kind::corner_object)
      object_tracker(k).prepare(frame);
}

TargetResult PoseStage::track_object(size_t index, const FrameDetections& frame,
                                     TargetState& state, DetectionClock* detection) {
  const detect::TargetModel& t = models_[index];
  ObjectTracker& tracker = object_tracker(index);
  const auto points = frame.points.find(t.detector);
  static const std::vector<cv::Point2d> none;
  const ObjectTrack o = tracker.track(state, points != frame.points.end() ? points->second : none,
                                      frame.gray.empty() ? nullptr : &frame.gray);
  if (detection) {
    detection->wall_ms += o.detect_ms;
    detection->cpu_ms += o.detect_cpu_ms;
  }
  TargetResult r;
  r.target = t.name;
  r.status = o.status;
  r.method = o.method;
  r.points = o.points;
  r.searched = o.searched;
  r.found_by_search = o.found_by_search;
  r.relocalized = o.relocalized;
  r.search_exhausted = o.search.exhausted;
  r.search_ms = o.search_ms;
  r.uncertain = o.status == TargetStatus::ok && o.uncertain;
  if (o.status == TargetStatus::ok) {
    r.cam_from_target = o.cam_from_target;
    r.rms_px = o.rms_px;
    r.predicted_error = o.predicted_error;
    r.confidence = o.confidence;
    for (const auto& e : o.edges)
      r.evidence_px.insert(r.evidence_px.end(), e.points.begin(), e.points.end());
    // Edge-tracked poses: the covariance of the fit to the edge points (core/
    // pose_covariance.hpp, edge_pose_covariance), at this frame's residual noise.
    double noise_px = kNaN;
    if (const auto cov = tracker.edge_covariance(o.cam_from_target, o.edges, o.edge_ids,
                                                 kMinCovarianceNoisePx, &noise_px)) {
      r.covariance = *cov;
      r.covariance_noise_px = noise_px;
    }
  }
  return r;
}

// The frame's pose through the target's filter. Its measurement covariance comes from this
// frame's evidence: the points' geometry at the pose (pose_covariance.hpp) at the image noise
// the residuals show. Four corners leave 2 degrees of freedom over the 6 of a pose, too few
// for one frame's estimate, so the noise is a running mean over the target's frames.
void PoseStage::smooth(const detect::Correspondences& c, TargetState& state, double time_s,
                       TargetResult& r) const {
  if (state.noise_px2 < 0) return;
  // The filter was tuned (measurement_inflation, BENCHMARKS) with twice the per-coordinate
  // noise estimate (the squared RMS point distance, N rms^2 summed over 2N coordinates, was
  // taken per coordinate); kept, bit for bit (2x is exact), so that its results stand.
  const double sigma_px = std::max(std::sqrt(2 * state.noise_px2), smoothing_->min_noise_px);
  const auto covariance =
      pose_covariance(r.cam_from_target, c.object, camera_.normalized_length(sigma_px));
  if (!covariance) return;
  if (!state.filter) state.filter.emplace(*smoothing_);
  const PoseFilter::Output out = state.filter->update(time_s, r.cam_from_target, *covariance);
  r.smoothed = out.pose;
  r.smooth = out.state;
}

void PoseStage::smooth_late(double time_s, std::vector<TargetResult>& rows) const {
  if (lag() <= 0) return;
  for (TargetResult& r : rows) {
    if (r.smooth == SmoothState::none) continue;
    const TargetState* s = state(r.target);
    if (!s || !s->filter) continue;
    if (const auto pose = s->filter->smoothed(time_s)) r.smoothed = *pose;
    // A measurement the frames after it confirmed (a jump) is no longer an outlier.
    if (const auto st = s->filter->state_at(time_s)) r.smooth = *st;
  }
}

TargetResult PoseStage::solve_target(const detect::Correspondences& c, TargetState& state,
                                     double time_s) const {
  TargetResult r;
  r.target = c.target;
  r.points = static_cast<int>(c.object.size());
  std::vector<Vec2> image(c.image_px.size()), pixels(c.image_px.size());
  for (size_t i = 0; i < image.size(); ++i) {
    pixels[i] = Vec2(c.image_px[i].x, c.image_px[i].y);
    image[i] = camera_.normalized_from_pixel(pixels[i]);  // distortion removed
  }
  SolveOptions options;
  if (state.last) options.posit.warm_start = &*state.last;  // sec. 7
  const PoseResult solved = solve(Method::automatic, c.object, image, options);
  PoseResult chosen = solved;
  if (solved.alternative() && state.last && solved.alternative()->ok() &&
      solved.alternative()->residual_rms < kAmbiguityResidualRatio * chosen.residual_rms) {
    // Residuals do not decide: continuity with the previous frame does.
    const Mat3& before = state.last->rotation;
    if (rotation_error_rad(before, solved.alternative()->cam_from_object.rotation) <
        rotation_error_rad(before, chosen.cam_from_object.rotation))
      chosen = *solved.alternative();
  }
  r.status = target_status(chosen.status);
  r.method = track_method(solved.method);
  if (!chosen.ok()) {
    state.last.reset();
    state.before.reset();
    return r;
  }
  r.cam_from_target = chosen.cam_from_object;
  r.rms_px = reprojection_rms_px(camera_, chosen.cam_from_object, c.object, pixels);
  state.accept(chosen.cam_from_object);
  // The target's noise: each frame's sum of squared residuals (N rms^2) over its 2N - 6
  // degrees of freedom (as noise_from_residual, squared), pooled over the frames.
  const double n = static_cast<double>(c.object.size()), dof = 2 * n - 6;
  if (dof > 0 && std::isfinite(r.rms_px)) {
    const double s2 = r.rms_px * r.rms_px * n / dof;
    state.noise_px2 = state.noise_px2 < 0 ? s2 : 0.9 * state.noise_px2 + 0.1 * s2;
  }
  if (state.noise_px2 >= 0) {
    const double sigma_px = std::max(std::sqrt(state.noise_px2), kMinCovarianceNoisePx);
    if (const auto cov = pose_covariance_px(camera_, r.cam_from_target, c.object, sigma_px)) {
      r.covariance = *cov;
      r.covariance_noise_px = sigma_px;
    }
  }
  if (smoothing_) smooth(c, state, time_s, r);
  if (assumed_noise_px_ > 0 && c.object.size() >= 4) {
    // What NPL's linear solution on these points would be off by at this noise: the
    // geometry's conditioning, frame by frame (a few tens of microseconds for <= 8 points).
    NplOptions npl_options;
    npl_options.assumed_noise = camera_.normalized_length(assumed_noise_px_);
    r.predicted_error = npl(c.object, image, npl_options).predicted_error;
  }
  return r;
}

}  // namespace artrack::track
