#include "artrack/track/pose_filter.hpp"

#include "artrack/core/option_checks.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>

namespace artrack::track {

namespace {
constexpr int kMaxLag = 30;
// Chi-square, 3 degrees of freedom, 99.9 %: the translation part of an innovation.
constexpr double kMovedChi2 = 16.27;
// The next frame of a 20-60 fps video (1.2 frames at 24 fps): a jump is confirmed by the frame
// right after it.
constexpr double kNextFrameS = 0.05;
}  // namespace

bool PoseFilterOptions::is_valid(std::string* why) const {
  const auto fails = [why](const char* name, const char* range, double value) {
    return detail::option_fails(why, name, range, value);
  };
  const auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  const std::pair<const char*, double> positives[] = {
      {"angular_acceleration", angular_acceleration}, {"linear_acceleration", linear_acceleration},
      {"measurement_inflation", measurement_inflation}, {"min_noise_px", min_noise_px},
      {"gate_chi2", gate_chi2}, {"max_gap_s", max_gap_s}};
  for (const auto& [name, value] : positives)
    if (!positive(value)) return fails(name, "finite and > 0", value);
  if (reset_after < 1) return fails("reset_after", ">= 1", reset_after);
  if (warmup < 0) return fails("warmup", ">= 0", warmup);
  static_assert(kMaxLag == 30);
  if (lag < 0 || lag > kMaxLag) return fails("lag", "0..30", lag);
  return true;
}

std::string_view to_string(SmoothState state) {
  switch (state) {
    case SmoothState::none: return "none";
    case SmoothState::filtered: return "filtered";
    case SmoothState::outlier: return "outlier";
    case SmoothState::reset: return "reset";
  }
  return "none";
}

void PoseFilter::start(double time_s, const Pose& measured, const Mat6& covariance,
                       bool keep_adapt) {
  started_ = true;
  time_s_ = time_s;
  rotation_ = measured.rotation;
  translation_ = measured.translation;
  angular_velocity_.setZero();
  velocity_.setZero();
  rejected_ = 0;
  since_start_ = 0;
  if (!keep_adapt) adapt_ = 1;
  p_.setZero();
  p_.topLeftCorner<6, 6>() = covariance * options_.measurement_inflation;
  // Velocities unknown: a generous prior (a quarter turn a second; the target's distance a
  // second), which the next few frames replace.
  const double distance = std::max(measured.translation.norm(), 1e-6);
  p_.block<3, 3>(6, 6) = Mat3::Identity() * (1.5 * 1.5);
  p_.block<3, 3>(9, 9) = Mat3::Identity() * (distance * distance);
  record(time_s, /*start=*/true, nominal(), p_, Mat12::Identity(), SmoothState::reset, measured,
         covariance);
}

PoseFilter::Nominal PoseFilter::nominal() const {
  return {rotation_, translation_, angular_velocity_, velocity_};
}

void PoseFilter::record(double time_s, bool start, const Nominal& predicted,
                        const Mat12& p_predicted, const Mat12& transition, SmoothState state,
                        const Pose& measured, const Mat6& covariance) {
  if (options_.lag <= 0) return;
  history_.push_back({time_s, start, state, predicted, nominal(), p_predicted, p_, transition,
                      measured, covariance * options_.measurement_inflation});
  while (history_.size() > static_cast<size_t>(options_.lag) + 1) history_.pop_front();
}

std::optional<Pose> PoseFilter::smoothed(double time_s) const {
  size_t k = history_.size();
  for (size_t i = 0; i < history_.size(); ++i)
    if (history_[i].time_s == time_s) k = i;
  if (k == history_.size()) return std::nullopt;
  // The newest update of the same run: the chain stops before a restart.
  size_t newest = k;
  while (newest + 1 < history_.size() && !history_[newest + 1].start) ++newest;
  Nominal x = history_[newest].filtered;
  for (size_t j = newest; j > k; --j) {
    const Step& next = history_[j];
    const Step& here = history_[j - 1];
    // C = P_j|j F^T P_j+1|j^-1 (P symmetric: C^T = P_j+1|j^-1 F P_j|j).
    const Mat12 c = next.p_predicted.ldlt().solve(next.transition * here.p_filtered).transpose();
    Vec12 d;
    d.head<3>() = rodrigues_from_rotation(x.rotation * next.predicted.rotation.transpose());
    d.segment<3>(3) = x.translation - next.predicted.translation;
    d.segment<3>(6) = x.angular_velocity - next.predicted.angular_velocity;
    d.tail<3>() = x.velocity - next.predicted.velocity;
    const Vec12 e = c * d;
    x.rotation = rotation_from_rodrigues(e.head<3>()) * here.filtered.rotation;
    x.translation = here.filtered.translation + e.segment<3>(3);
    x.angular_velocity = here.filtered.angular_velocity + e.segment<3>(6);
    x.velocity = here.filtered.velocity + e.tail<3>();
  }
  const Step& at = history_[k];
  if (at.state != SmoothState::outlier) {
    // The measurement was used: a smoothed pose that it rules out (beyond the gate under its
    // own covariance) is the backward pass carrying a later jump into this frame, which the
    // model's white acceleration cannot tell from noise. The measurement is drawn instead.
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = rodrigues_from_rotation(x.rotation * at.measured.rotation.transpose());
    d.tail<3>() = x.translation - at.measured.translation;
    const Eigen::LDLT<Mat6> ldlt(at.covariance);
    if (!(d.dot(ldlt.solve(d)) <= options_.gate_chi2)) return at.measured;
  }
  return Pose(x.rotation, x.translation);
}

std::optional<SmoothState> PoseFilter::state_at(double time_s) const {
  for (const Step& step : history_)
    if (step.time_s == time_s) return step.state;
  return std::nullopt;
}

bool PoseFilter::confirms(const Measurement& before, const Measurement& now, const Mat6& s,
                          double m2_prediction) const {
  // `before` carried on to now's time by the filter's velocity, or standing still (a jerk of
  // the aim that the filter took in part leaves it a velocity the camera does not have): the
  // nearer of the two, in the metric of now's innovation (its covariance plus before's noise).
  const double dt = now.time_s - before.time_s;
  const Eigen::LDLT<Mat6> ldlt(Mat6(s + before.covariance * options_.measurement_inflation));
  double nearest = std::numeric_limits<double>::infinity();
  for (const double carried : {1.0, 0.0}) {
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = rodrigues_from_rotation(now.pose.rotation *
                                          (rotation_from_rodrigues(angular_velocity_ * dt * carried) *
                                           before.pose.rotation).transpose());
    d.tail<3>() = now.pose.translation - (before.pose.translation + velocity_ * dt * carried);
    nearest = std::min(nearest, d.dot(ldlt.solve(d)));
  }
  // Twice as near to the rejected measurement as to the prediction (4x in squared distance):
  // the camera is where the rejected frame said. A bad frame followed by a good one is the
  // other way round.
  return 4 * nearest < m2_prediction;
}

PoseFilter::Mat12 PoseFilter::predict(double dt) {
  rotation_ = rotation_from_rodrigues(angular_velocity_ * dt) * rotation_;
  translation_ += velocity_ * dt;
  Mat12 f = Mat12::Identity();
  f.block<3, 3>(0, 6) = Mat3::Identity() * dt;
  f.block<3, 3>(3, 9) = Mat3::Identity() * dt;
  // White acceleration over dt: per axis [dt^3/3 dt^2/2; dt^2/2 dt] times the density.
  const double distance = std::max(translation_.norm(), 1e-6);
  const double qa = options_.angular_acceleration * options_.angular_acceleration * adapt_;
  const double ql = std::pow(options_.linear_acceleration * distance, 2) * adapt_;
  Mat12 q = Mat12::Zero();
  for (int block = 0; block < 2; ++block) {
    const double s = block == 0 ? qa : ql;
    const int pos = block == 0 ? 0 : 3, vel = block == 0 ? 6 : 9;
    q.block<3, 3>(pos, pos) = Mat3::Identity() * s * dt * dt * dt / 3;
    q.block<3, 3>(pos, vel) = Mat3::Identity() * s * dt * dt / 2;
    q.block<3, 3>(vel, pos) = Mat3::Identity() * s * dt * dt / 2;
    q.block<3, 3>(vel, vel) = Mat3::Identity() * s * dt;
  }
  p_ = f * p_ * f.transpose() + q;
  return f;
}

PoseFilter::Output PoseFilter::update(double time_s, const Pose& measured, const Mat6& covariance) {
  Output out;
  const double dt = time_s - time_s_;
  if (!started_ || !(dt > 0) || dt > options_.max_gap_s || !covariance.allFinite()) {
    rejected_measurements_.clear();
    start(time_s, measured, covariance);
    out.pose = measured;
    out.state = SmoothState::reset;
    return out;
  }
  const Mat12 transition = predict(dt);
  const Nominal predicted = nominal();
  const Mat12 p_predicted = p_;
  time_s_ = time_s;
  Eigen::Matrix<double, 6, 1> innovation;
  innovation.head<3>() = rodrigues_from_rotation(measured.rotation * rotation_.transpose());
  innovation.tail<3>() = measured.translation - translation_;
  const Mat6 s = p_.topLeftCorner<6, 6>() + covariance * options_.measurement_inflation;
  const Eigen::LDLT<Mat6> ldlt(s);
  out.mahalanobis2 = innovation.dot(ldlt.solve(innovation));
  const bool gated = since_start_ >= options_.warmup;
  const Measurement here{time_s, measured, covariance};
  // A jump of the camera moves the target's position too (a cut; a jerk of the aim turns the
  // camera about its centre, so the target moves across the view); the planar ambiguity's
  // other minimum does not (it keeps the tag's centre where the image puts it), and far, small
  // tags flip two frames running often enough: a rotation alone needs reset_after frames.
  // Measured against the two measurements' own noise: the prediction's spread, wide open in a
  // shake, would hide the move.
  bool moved = false;
  if (!rejected_measurements_.empty()) {
    const Vec3 dt_innovation = innovation.tail<3>();
    const Mat3 noise = (covariance + rejected_measurements_.back().covariance)
                           .bottomRightCorner<3, 3>() * options_.measurement_inflation;
    moved = dt_innovation.dot(Eigen::LDLT<Mat3>(noise).solve(dt_innovation)) > kMovedChi2;
  }
  // And only by the very next frame: a rejected frame and one seen again after frames without
  // the target (a far tag lost and found) may be the same flip twice.
  const bool next_frame =
      !rejected_measurements_.empty() && time_s - rejected_measurements_.back().time_s <= kNextFrameS;
  if (moved && next_frame &&
      confirms(rejected_measurements_.back(), here, s, out.mahalanobis2)) {
    // The frame before was no outlier: this one confirms it, so the camera jumped there (a
    // cut, a jerk of the aim). Restart from it and take this frame again on top; the frames
    // before it that nothing confirmed stay outliers. The process noise's adaptation starts
    // afresh: the restart explains the jump, and keeping it open (as the reset below does)
    // let the next bad frames through on the development clips.
    const Measurement first = rejected_measurements_.back();
    while (!history_.empty() && history_.back().time_s >= first.time_s) history_.pop_back();
    rejected_measurements_.clear();
    start(first.time_s, first.pose, first.covariance, /*keep_adapt=*/false);
    return update_unchecked(time_s, measured, covariance);
  }
  if (gated && !(out.mahalanobis2 <= options_.gate_chi2)) {
    // Two disagreeing frames running: the motion is rougher than the model (a shaking hand, a
    // pan); the process noise opens up tenfold, and stays open through a reset.
    if (rejected_ >= 1) adapt_ = std::min(options_.max_adapt, adapt_ * 10);
    if (++rejected_ >= options_.reset_after) {
      rejected_measurements_.clear();
      start(time_s, measured, covariance, /*keep_adapt=*/true);
      out.pose = measured;
      out.state = SmoothState::reset;
      return out;
    }
    rejected_measurements_.push_back(here);
    if (rejected_measurements_.size() > static_cast<size_t>(options_.reset_after))
      rejected_measurements_.erase(rejected_measurements_.begin());
    out.pose = Pose(rotation_, translation_);
    out.state = SmoothState::outlier;
    record(time_s, false, predicted, p_predicted, transition, SmoothState::outlier, measured,
           covariance);
    return out;
  }
  rejected_ = 0;
  rejected_measurements_.clear();
  return correct(out, measured, covariance, predicted, p_predicted, transition, innovation, ldlt);
}

PoseFilter::Output PoseFilter::update_unchecked(double time_s, const Pose& measured,
                                                const Mat6& covariance) {
  Output out;
  const Mat12 transition = predict(time_s - time_s_);
  const Nominal predicted = nominal();
  const Mat12 p_predicted = p_;
  time_s_ = time_s;
  Eigen::Matrix<double, 6, 1> innovation;
  innovation.head<3>() = rodrigues_from_rotation(measured.rotation * rotation_.transpose());
  innovation.tail<3>() = measured.translation - translation_;
  const Eigen::LDLT<Mat6> ldlt(Mat6(p_.topLeftCorner<6, 6>() +
                                    covariance * options_.measurement_inflation));
  out.mahalanobis2 = innovation.dot(ldlt.solve(innovation));
  return correct(out, measured, covariance, predicted, p_predicted, transition, innovation, ldlt);
}

PoseFilter::Output PoseFilter::correct(Output out, const Pose& measured, const Mat6& covariance,
                                       const Nominal& predicted, const Mat12& p_predicted,
                                       const Mat12& transition,
                                       const Eigen::Matrix<double, 6, 1>& innovation,
                                       const Eigen::LDLT<Mat6>& ldlt) {
  ++since_start_;
  // The normalized innovation of an accepted frame, 1 on average when the model holds. A
  // rejected one does not count: an isolated bad frame must not open the filter (a pan's
  // innovations grow over a few frames, inside the gate, and open it in time).
  // Not capped at the gate: in the warm-up frames (not gated) a large innovation is the
  // quickest sign of motion rougher than the model, and opens the filter at once.
  const double nis = (std::isfinite(out.mahalanobis2) ? out.mahalanobis2 : options_.gate_chi2) / 6;
  const double a = 1 / std::max(1.0, options_.adapt_frames);
  adapt_ = std::clamp((1 - a) * adapt_ + a * nis * nis * adapt_, 1.0, options_.max_adapt);
  // K = P H^T S^-1 with H = [I6 0]; Joseph form keeps P symmetric and positive.
  const Eigen::Matrix<double, 12, 6> k = ldlt.solve(p_.leftCols<6>().transpose()).transpose();
  const Vec12 correction = k * innovation;
  rotation_ = rotation_from_rodrigues(correction.head<3>()) * rotation_;
  translation_ += correction.segment<3>(3);
  angular_velocity_ += correction.segment<3>(6);
  velocity_ += correction.tail<3>();
  Mat12 ikh = Mat12::Identity();
  ikh.leftCols<6>() -= k;
  p_ = ikh * p_ * ikh.transpose() +
       k * (covariance * options_.measurement_inflation) * k.transpose();
  p_ = 0.5 * (p_ + p_.transpose());
  out.pose = Pose(rotation_, translation_);
  out.state = SmoothState::filtered;
  record(time_s_, false, predicted, p_predicted, transition, SmoothState::filtered, measured,
         covariance);
  return out;
}

}  // namespace artrack::track
