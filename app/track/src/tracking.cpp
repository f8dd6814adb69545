#include "artrack/track/tracking.hpp"

#include <cmath>

#include "artrack/core/option_checks.hpp"

namespace artrack::track {

bool TrackingOptions::is_valid(std::string* why) const {
  using detail::option_fails;
  const auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  if (!positive(gate_px)) return option_fails(why, "gate_px", "finite and > 0", gate_px);
  if (!positive(max_rms_px)) return option_fails(why, "max_rms_px", "finite and > 0", max_rms_px);
  if (!positive(edge_range_px))
    return option_fails(why, "edge_range_px", "finite and > 0", edge_range_px);
  if (!(edge_hypotheses >= 1 && edge_hypotheses <= 8))
    return option_fails(why, "edge_hypotheses", "in [1, 8]", edge_hypotheses);
  if (!(face_appear_deg > 0 && face_appear_deg <= 90))
    return option_fails(why, "face_appear_deg", "in (0, 90]", face_appear_deg);
  // Hysteresis: a face seen stays seen until it turns further than it appeared at.
  if (!(face_disappear_deg >= face_appear_deg && face_disappear_deg <= 90))
    return option_fails(why, "face_disappear_deg", "in [face_appear_deg, 90]", face_disappear_deg);
  if (facing && !(facing->allFinite() && facing->norm() > 0))
    return option_fails(why, "facing: must be a finite, non-zero direction");
  if (!positive(point_noise_px))
    return option_fails(why, "point_noise_px", "finite and > 0", point_noise_px);
  if (!(search_budget_ms >= 0 && search_budget_ms <= 1e6))
    return option_fails(why, "search_budget_ms", "in [0, 1e6] (0: no clock)", search_budget_ms);
  if (!(search_max_bases >= 1))
    return option_fails(why, "search_max_bases", ">= 1", static_cast<double>(search_max_bases));
  if (!(min_confidence >= 0 && min_confidence <= 1))
    return option_fails(why, "min_confidence", "in [0, 1]", min_confidence);
  if (initial_cam_from_target && !(initial_cam_from_target->rotation.allFinite() &&
                                   initial_cam_from_target->translation.allFinite()))
    return option_fails(why, "initial_cam_from_target: must be finite");
  if (!initial_cam_from_target && !acquire)
    return option_fails(why, "acquire: false needs initial_cam_from_target (nothing to start from)");
  if (!use_points && edges == Edges::none)
    return option_fails(why, "use_points: false needs edges (nothing to track)");
  return true;
}

bool needs_gray_frame(const detect::TargetModel& model, const TrackingOptions& tracking) {
  return model.kind == detect::TargetModel::Kind::corner_object &&
         (tracking.edges != TrackingOptions::Edges::none ||
          (tracking.use_points && model.detector == detect::TargetModel::PointDetector::corners));
}

bool needs_frame_blobs(const detect::TargetModel& model, const TrackingOptions& tracking) {
  return model.kind == detect::TargetModel::Kind::corner_object && tracking.use_points &&
         model.detector != detect::TargetModel::PointDetector::corners;
}

TargetStatus target_status(Status solver_status) {
  switch (solver_status) {
    case Status::ok:
      return TargetStatus::ok;
    case Status::too_few:
      return TargetStatus::too_few;
    case Status::degenerate:
      return TargetStatus::degenerate;
    case Status::not_converged:
      return TargetStatus::not_converged;
    case Status::invalid_input:
      return TargetStatus::invalid_input;
  }
  return TargetStatus::invalid_input;
}

std::string_view to_string(TargetStatus status) {
  switch (status) {
    case TargetStatus::not_seen:
      return "not_seen";
    case TargetStatus::ok:
      return to_string(Status::ok);
    case TargetStatus::too_few:
      return to_string(Status::too_few);
    case TargetStatus::degenerate:
      return to_string(Status::degenerate);
    case TargetStatus::not_converged:
      return to_string(Status::not_converged);
    case TargetStatus::invalid_input:
      return to_string(Status::invalid_input);
  }
  return "invalid_input";
}

TrackMethod track_method(Method solver_method) {
  switch (solver_method) {
    case Method::posit:
      return TrackMethod::posit;
    case Method::posit_oi:
      return TrackMethod::posit_oi;
    case Method::npl:
      return TrackMethod::npl;
    case Method::npl_oi:
      return TrackMethod::npl_oi;
    case Method::oi:
      return TrackMethod::oi;
    case Method::planar:
      return TrackMethod::planar;
    case Method::planar_oi:
      return TrackMethod::planar_oi;
    case Method::nll:
      return TrackMethod::nll;
    case Method::nll_oi:
      return TrackMethod::nll_oi;
    case Method::automatic:
      return TrackMethod::none;  // solve() always says which method it used
  }
  return TrackMethod::none;
}

std::string_view to_string(TrackMethod method) {
  switch (method) {
    case TrackMethod::none:
      return "";
    case TrackMethod::posit:
      return to_string(Method::posit);
    case TrackMethod::posit_oi:
      return to_string(Method::posit_oi);
    case TrackMethod::npl:
      return to_string(Method::npl);
    case TrackMethod::npl_oi:
      return to_string(Method::npl_oi);
    case TrackMethod::oi:
      return to_string(Method::oi);
    case TrackMethod::planar:
      return to_string(Method::planar);
    case TrackMethod::planar_oi:
      return to_string(Method::planar_oi);
    case TrackMethod::nll:
      return to_string(Method::nll);
    case TrackMethod::nll_oi:
      return to_string(Method::nll_oi);
    case TrackMethod::match_oi:
      return "match+oi";
    case TrackMethod::match_oi_edges:
      return "match+oi+edges";
    case TrackMethod::edges_oi:
      return "edges+oi";
    case TrackMethod::texture_oi:
      return "klt+oi";
  }
  return "";
}

std::string_view to_string(TrackState state) {
  switch (state) {
    case TrackState::none:
      return "";
    case TrackState::acquired:
      return "acquired";
    case TrackState::tracked:
      return "tracked";
    case TrackState::lost:
      return "lost";
    case TrackState::reacquired:
      return "reacquired";
    case TrackState::uncertain:
      return "uncertain";
  }
  return "";
}

Pose TargetState::predict() const {
  if (!last) return Pose{};
  return before ? *last * before->inverse() * *last : *last;
}

void TargetState::accept(const Pose& pose) {
  before = last;
  last = pose;
}

void TargetState::miss() { before.reset(); }

TrackState TargetState::record(bool posed, bool uncertain) {
  TrackState state = TrackState::none;
  if (posed) {
    state = had_pose ? TrackState::tracked : (ever ? TrackState::reacquired : TrackState::acquired);
    if (uncertain) state = TrackState::uncertain;
    if (!had_pose) ++acquisitions;
    had_pose = ever = true;
  } else {
    if (had_pose) {
      state = TrackState::lost;
      ++losses;
    }
    had_pose = false;
  }
  return state;
}

}  // namespace artrack::track
