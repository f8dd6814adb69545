// The vocabulary of the tracking library: how a corner_object target is tracked (its options,
// apart from the model's geometry in detect::TargetModel), the status, method and track state
// of a target in a frame (enums; strings only at the file boundary), and the per-target motion
// history that predicts the next pose.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "artrack/core/pose.hpp"
#include "artrack/track/pose_filter.hpp"
#include "artrack/track/keyframe.hpp"
#include "artrack/track/texture_points.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/detect/targets.hpp"

namespace artrack::track {

// How a corner_object target is followed from frame to frame. The model (points, faces, lines,
// which point detector finds its points) is detect::TargetModel's; these are the tracker's.
struct TrackingOptions {
  // The pose of the first frame (the tracker searches near it); none: the object is searched
  // for in the whole frame (object_acquisition.hpp) until it is found.
  std::optional<Pose> initial_cam_from_target;
  // After a loss (and without an initial pose), search the whole frame for the object.
  bool acquire = true;
  // The gate around each predicted point, and the largest reprojection RMS accepted before
  // the frame counts as lost (pixels).
  double gate_px = 14;
  double max_rms_px = 3;
  // Track from the model's points (unlabeled, matched by the POS deformation), and/or from its
  // edges observed as image lines, searched within edge_range_px of their predicted place: the
  // outline only (edges between a face seen and one not seen: against the background, where a
  // printed or seamed object has no competing edges), or every edge of a face seen (creases
  // too: plain objects). The model's own lines (a wireframe) are always searched. The pose
  // from the lines: OI with plane constraints from the prediction (NLL's linear solution as
  // the alternative), or NLL's linear solution alone, refined.
  bool use_points = true;
  enum class Edges { none, outline, all };
  Edges edges = Edges::none;
  double edge_range_px = 7;
  // Lines kept per searched edge (multiple-hypothesis moving edges, 1 to 8): above 1 the fit
  // takes each edge's line nearest the pose so far, and remakes the choice at the refined pose.
  // 1 (the default): each edge's best-supported line. 4 gained right frames and lost wrong ones
  // on the development seeds but drew more wrong frames on the held-out ones (docs/TRACKING.md,
  // "Several lines per edge"), and wrong frames drawn are what the verdict exists to prevent.
  int edge_hypotheses = 1;
  enum class EdgePose { oi, nll };
  EdgePose edge_pose = EdgePose::oi;
  // A face counts as seen when its normal is within face_appear_deg of the line of sight, and
  // stays seen up to face_disappear_deg (ViSP's cube settings: 65 and 75).
  double face_appear_deg = 65, face_disappear_deg = 75;
  // Coplanar points printed on one side of a plate (dots): the model-frame direction that side
  // faces; poses from behind are then never taken. None: seen from either side.
  std::optional<Vec3> facing;
  // Spot models: the model's declared symmetries (core/symmetry.hpp), maps S of the target's
  // frame onto itself (a die's 24 rotations). Readings of the spots that are symmetric images
  // of each other are one answer (the pose is defined up to these: Hodan et al. 2016 sec. 2);
  // readings no symmetry relates stay rivals (uncertain). Empty: no symmetry declared.
  std::vector<Pose> symmetries;
  // The point detector's centroid noise (pixels, one coordinate's deviation): two readings of
  // the points (a symmetric assignment, the planar pose's second minimum) whose residuals
  // differ by less than 3 of it are not told apart, and the pose is uncertain.
  double point_noise_px = 0.5;
  // The whole-frame point search's budget (milliseconds, at 640 x 480; scaled by the frame's
  // pixels where the frame is known).
  double search_budget_ms = 30;
  // And at most this many four-point bases (core's MatchOptions::max_bases), whatever the clock
  // says: with search_budget_ms 0 the search's extent is then the same on any machine.
  long search_max_bases = 2'000'000;
  // Edge-tracked objects: a pose is drawn (acquired, tracked, reacquired) only when its
  // evidence confidence (ObjectAcquirer::evidence: the share of its observable outline the image
  // explains beyond chance) is at least this; below it the pose is uncertain. Set from the
  // generated benchmark's development seeds, not from any one sequence (docs/TRACKING.md, "How
  // the numbers were chosen").
  double min_confidence = 0.7;
  // Objects with faces: follow texture points on the visible faces (texture_points.hpp) beside
  // the edges. Their pose is a start for the edges, vouches for a pose whose outline the image
  // does not show (a border, an occluder, a look-alike's rival lines), and carries a vouched
  // track through frames the edges lose. Off: edges alone (as before texture points).
  bool texture = true;
  // And let the texture vouch for an edge pose the outline's evidence left uncertain, where the
  // texture pose agrees with it. Off: it added wrong frames beside right ones (docs/TRACKING.md,
  // "Texture points"), and wrong frames drawn are what the verdict exists to prevent.
  bool texture_vouches = false;
  // Objects with faces: after a loss, find the object again from the print's features matched
  // against the last frame the image vouched for (keyframe.hpp), before the whole-frame search.
  // The pose found is refined on the edges and drawn only where the verdict vouches for it.
  bool relocalize = true;

  // Every field in range, the reason naming the field, its range and value
  // ("edge_range_px must be finite and > 0 (got 0)"). The tracker refuses options out of range
  // (every frame's status is invalid_input); a scene refuses them at load.
  bool is_valid(std::string* why = nullptr) const;
};

// What the tracker needs from detection for this target, before any prediction: the grey
// frame (edges, or corners found around the predicted object) or the frame's blobs.
bool needs_gray_frame(const detect::TargetModel& model, const TrackingOptions& tracking);
bool needs_frame_blobs(const detect::TargetModel& model, const TrackingOptions& tracking);

// A target's result in one frame. not_seen: nothing of it was detected; the others are the
// solver's (core's Status).
enum class TargetStatus { not_seen, ok, too_few, degenerate, not_converged, invalid_input };
TargetStatus target_status(Status solver_status);
std::string_view to_string(TargetStatus status);  // poses.csv's `status` column

// How the pose was found: a core solver (tags, chessboards), or the object tracker's
// combinations (points matched by the POS deformation, edges as lines).
enum class TrackMethod {
  none,
  posit, posit_oi, npl, npl_oi, oi, planar, planar_oi, nll, nll_oi,  // core's methods
  match_oi,        // unlabeled points matched (DeMenthon & Davis 1995 sec. 12), then OI
  match_oi_edges,  // the same, refined on the edges found from that pose
  edges_oi,        // edges from the prediction, OI with plane constraints
  texture_oi,      // texture points followed by KLT, OI (texture_points.hpp)
};
TrackMethod track_method(Method solver_method);
std::string_view to_string(TrackMethod method);  // poses.csv's `method` column

// The target's track across frames: acquired (first pose after none), tracked, lost (first
// frame without a pose after one), reacquired (a pose again after a loss), uncertain (a pose
// the image does not vouch for: corner_object edges with rivals the model cannot decide
// between; written, not drawn); none otherwise.
enum class TrackState { none, acquired, tracked, lost, reacquired, uncertain };
std::string_view to_string(TrackState state);  // poses.csv's `track` column ("" for none)

// The per-target history kept by the pose stage: the last accepted pose and the one before
// it (a constant-velocity prediction needs both, from consecutive accepted frames), and the
// acquisition/loss bookkeeping.
struct TargetState {
  // Pose smoothing (when on): the target's filter. The target's image noise estimate, per
  // coordinate (pixels^2: a running mean of the frames' squared residuals over their 2N - 6
  // degrees of freedom; -1 before any), for its covariance and the filter.
  std::optional<PoseFilter> filter;
  double noise_px2 = -1;
  std::optional<Pose> last;    // last accepted pose (objects: the initial pose before any)
  std::optional<Pose> before;  // the accepted pose before `last`, when the two are consecutive
  // corner_object targets: the faces seen at the last accepted pose (the visibility
  // hysteresis of ObjectTracker; empty before the first).
  std::vector<bool> faces_seen;
  // corner_object targets: the initial pose was taken; frames missed in a row; where the
  // whole-frame search stopped when its budget ran out (object_acquisition.hpp).
  bool started = false;
  // The last accepted pose was one the image (or the user's initial pose) vouched for: only
  // then does closeness to it decide between readings the image cannot tell apart. Spots: and
  // which spot is which model point was decided (it stays known through a frame whose pose
  // alone was uncertain, the planar pose's two minima).
  bool vouched = false;
  bool assignment_known = false;
  // Spots: the last pose whose assignment was decided, and frames since (a re-acquisition after
  // a few frames of lost or undecided spots chooses among its readings by it).
  std::optional<Pose> vouched_pose;
  int since_vouched = 0;
  // corner_object targets: each model edge's polarity (+1, -1) and contrast (grey levels per
  // pixel) when last observed in a frame the image vouched for (0 where unknown): what decides
  // between two lines the rigid model fits equally well (ObjectTracker's rival edges).
  std::vector<int> edge_polarity;
  std::vector<double> edge_strength;
  // corner_object targets with faces: the texture points followed (TrackingOptions::texture).
  TextureTrack texture;
  // corner_object targets with faces: the last frame the image vouched for, to find the object
  // again from after a loss (TrackingOptions::relocalize).
  Keyframe keyframe;
  int missed = 0;
  long search_cursor = 0;
  bool had_pose = false;       // the previous frame with a row for this target had a pose
  bool ever = false;           // some frame had a pose
  int acquisitions = 0, losses = 0;

  // Constant velocity between accepted frames; the last pose alone after a miss.
  Pose predict() const;
  void accept(const Pose& pose);  // `last` becomes `before`
  void miss();                    // the velocity is no longer known
  // The track state of this frame's row, with the counts updated. An uncertain pose counts as
  // a pose for the acquisitions and losses.
  TrackState record(bool posed, bool uncertain = false);
};

}  // namespace artrack::track
