// Pose smoothing: a per-target filter over SE(3) (opt-in, `artrack overlay --smooth`).
//
// Model: constant velocity in rotation and translation, driven by white acceleration noise
// (an error-state Kalman filter: nominal R, t, angular velocity w and velocity v, a 12-vector
// of errors with covariance P; rotations perturbed on the left, R' = exp([dtheta]x) R, as in
// core/pose_covariance.hpp). Each measurement is a frame's pose with its own covariance, from
// that frame's evidence: the Gauss-Newton covariance of its points at the noise its residual
// shows (pose_covariance.hpp), so a frame whose tag is small, oblique or blurred moves the
// estimate less than a sharp head-on one.
//
// Outliers: a measurement whose innovation is improbable under the filter's own prediction
// (Mahalanobis distance squared above the chi-square gate, 6 degrees of freedom) is not used:
// a planar flip or a bad frame does not drag the track, and the filter reports its prediction
// for that frame (`outlier`). A rejected measurement that the very next frame confirms (the
// next one lies much nearer to it than to the prediction, and the target moved beyond the two
// measurements' translation noise: the camera jumped, at a cut or a jerk of the aim; a planar
// flip keeps the tag's centre) was no outlier: the filter restarts from it and takes the frames after it
// again (`reset`), so that the causal filter draws at most the jump's first frame from its
// prediction, and with look-ahead (smoothed()) none. If the measurements disagree with the
// prediction and with each other for `reset_after` frames running, the filter restarts from
// the newest. A gap longer than `max_gap_s` restarts it too.
//
// With look-ahead a smoothed pose is never drawn where its own measurement rules it out: one
// whose distance to an accepted measurement is beyond the gate under that measurement's
// covariance alone (the backward pass carried a neighbour's jump into it) gives way to the
// measurement.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <deque>
#include <optional>
#include <string_view>
#include <vector>

#include "artrack/core/pose.hpp"
#include "artrack/core/pose_covariance.hpp"

namespace artrack::track {

struct PoseFilterOptions {
  // Process noise: the spectral density of the angular acceleration (rad/s^2 over sqrt(Hz),
  // so the velocity drifts by about that much per second) and of the linear acceleration in
  // units of the target's distance (a hand-held camera at 0.4 m shaking by 4 cm/s^2 is 0.1).
  double angular_acceleration = 0.5;
  double linear_acceleration = 0.1;
  // Measurement covariances are scaled by this: corner errors of one tag are correlated
  // (they share its edges), so the independent-noise covariance is optimistic.
  double measurement_inflation = 2.0;
  // Manoeuvres: the process noise is scaled by the recent normalized innovation (its running
  // mean over about `adapt_frames` frames, relative to its expectation, capped at
  // `max_adapt`), so a pan that starts opens the filter within a frame or two instead of
  // lagging (or being taken for outliers), and a steady hand gets the full smoothing.
  double adapt_frames = 30;
  double max_adapt = 1e4;
  // Image noise never taken below this (pixels), however small the residual.
  double min_noise_px = 0.05;
  double gate_chi2 = 22.46;  // chi-square, 6 dof, 99.9 %
  int reset_after = 3;
  // After a (re)start the velocity comes from a frame or two and is not yet worth gating
  // against: the first `warmup` measurements are always taken.
  int warmup = 3;
  double max_gap_s = 0.5;
  // Fixed-lag smoothing (Rauch-Tung-Striebel over the last `lag` updates): a recorded clip's
  // pose at frame f is estimated from the frames after it too, up to f + lag, so it neither
  // lags a manoeuvre nor follows each measurement's noise (the jitter on the bundled sample is
  // in BENCHMARKS.md). 0: the causal filter alone (each pose from the frames before it).
  int lag = 3;
  // The reason names the field, its range and the value ("lag must be 0..30 (got 31)").
  bool is_valid(std::string* why = nullptr) const;
};

enum class SmoothState {
  none,      // not filtered (smoothing off, or no covariance for this target's pose)
  filtered,  // the measurement was used
  outlier,   // the measurement was rejected; the pose given is the filter's prediction
  reset,     // the filter (re)started from this measurement
};
std::string_view to_string(SmoothState state);

class PoseFilter {
 public:
  explicit PoseFilter(const PoseFilterOptions& options = {}) : options_(options) {}

  struct Output {
    Pose pose;
    SmoothState state = SmoothState::none;
    double mahalanobis2 = 0;  // the innovation's squared Mahalanobis distance (0 on reset)
  };
  // One measurement at time `time_s` (seconds, increasing) with its 6x6 covariance in
  // (dtheta, dt) as pose_covariance.hpp defines them. Frames without a measurement need no
  // call: the next update predicts across them.
  Output update(double time_s, const Pose& measured, const Mat6& covariance);
  bool started() const { return started_; }
  // The smoothed pose at the update made at `time_s` (one of the last `lag` + 1), from every
  // update since within the same run of the filter (none across a restart): the RTS backward
  // pass from the newest filtered state, x_k^s = x_k|k + C_k (x_k+1^s - x_k+1|k) with
  // C_k = P_k|k F_k^T P_k+1|k^-1, on the error state (rotations differenced on the left).
  // Nothing when no update was made at that time or it is no longer kept.
  std::optional<Pose> smoothed(double time_s) const;
  // The state of the update made at `time_s` as the frames since have left it (an outlier
  // that the next frame confirmed is `reset`, the frames replayed after it `filtered`), or
  // nothing when it is no longer kept (the last `lag` + 1 updates are).
  std::optional<SmoothState> state_at(double time_s) const;

 private:
  using Vec12 = Eigen::Matrix<double, 12, 1>;
  using Mat12 = Eigen::Matrix<double, 12, 12>;
  // One update as the backward pass needs it: the state before it (predicted) and after it
  // (filtered), and the transition that led from the last one.
  struct Nominal {
    Mat3 rotation = Mat3::Identity();
    Vec3 translation = Vec3::Zero(), angular_velocity = Vec3::Zero(), velocity = Vec3::Zero();
  };
  struct Step {
    double time_s = 0;
    bool start = false;  // a (re)start: nothing before it is smoothed with it
    SmoothState state = SmoothState::filtered;
    Nominal predicted, filtered;
    Mat12 p_predicted, p_filtered, transition;
    Pose measured;
    Mat6 covariance = Mat6::Zero();  // the measurement's, inflated
  };
  // A rejected measurement, kept until the next frames decide whether it was a jump.
  struct Measurement {
    double time_s = 0;
    Pose pose;
    Mat6 covariance;
  };
  // Whether `now` (innovation covariance s, squared Mahalanobis distance m2_prediction to the
  // prediction) confirms the rejected measurement `before`: it lies much nearer to it, carried
  // on by the filter's velocity, than to the prediction.
  bool confirms(const Measurement& before, const Measurement& now, const Mat6& s,
                double m2_prediction) const;
  void start(double time_s, const Pose& measured, const Mat6& covariance, bool keep_adapt = false);
  Output update_unchecked(double time_s, const Pose& measured, const Mat6& covariance);
  Mat12 predict(double dt);  // returns the transition
  Nominal nominal() const;
  void record(double time_s, bool start, const Nominal& predicted, const Mat12& p_predicted,
              const Mat12& transition, SmoothState state, const Pose& measured,
              const Mat6& covariance);
  // The Kalman update of an accepted measurement (after predict()).
  Output correct(Output out, const Pose& measured, const Mat6& covariance,
                 const Nominal& predicted, const Mat12& p_predicted, const Mat12& transition,
                 const Eigen::Matrix<double, 6, 1>& innovation, const Eigen::LDLT<Mat6>& ldlt);
  std::deque<Step> history_;

  PoseFilterOptions options_;
  bool started_ = false;
  double time_s_ = 0;
  Mat3 rotation_ = Mat3::Identity();
  Vec3 translation_ = Vec3::Zero(), angular_velocity_ = Vec3::Zero(), velocity_ = Vec3::Zero();
  Mat12 p_ = Mat12::Zero();
  int rejected_ = 0;  // consecutive outliers
  std::vector<Measurement> rejected_measurements_;  // theirs, oldest first
  int since_start_ = 0;  // measurements taken since the last (re)start
  double adapt_ = 1;  // the process noise's current scale
};

}  // namespace artrack::track
