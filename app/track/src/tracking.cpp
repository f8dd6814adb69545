#include "artrack/track/tracking.hpp"

namespace artrack::track {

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
