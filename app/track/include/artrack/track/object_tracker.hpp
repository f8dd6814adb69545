// Tracking of a corner_object target from frame to frame: its unlabeled points (corners or
// blobs) by the POS-deformation correspondence (DeMenthon & Davis 1995 sec. 12, 17), and, where the
// model has edges, its edges observed in the image as lines (moving edges) for NLL and OI with
// plane constraints (Ansar & Daniilidis 2003 sec. 2.3; Lu, Hager & Mjolsness 2000's OI with
// V_i = I - n n^T).
#pragma once

#include <time.h>

#include <chrono>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/correspondence.hpp"
#include "artrack/core/nll.hpp"
#include "artrack/core/pose_covariance.hpp"
#include "artrack/core/pose.hpp"
#include "artrack/detect/edges.hpp"
#include "artrack/detect/targets.hpp"
#include "artrack/track/object_acquisition.hpp"
#include "artrack/track/spot_faces.hpp"
#include "artrack/track/texture_points.hpp"
#include "artrack/track/tracking.hpp"

namespace artrack::track {

// What one frame gave for one target.
struct ObjectTrack {
  TargetStatus status = TargetStatus::not_converged;  // ok when accepted
  TrackMethod method = TrackMethod::none;  // match_oi, match_oi_edges, edges_oi or nll_oi
  Pose cam_from_target;
  double rms_px = 0;  // corners: reprojection RMS of the matched corners; edges: RMS distance
                      // of the edge points to the projected model edges
  int points = 0;     // corners matched, or edges observed
  double coverage = 0;  // edges: share of the predicted edges' samples found on their lines
  std::vector<detect::EdgeObservation> edges;  // observed edges of the accepted pose
  std::vector<int> edge_ids;                    // their model edges
  double predicted_error = kNaN;  // NLL's sec. 3.1 prediction at the assumed noise, or NaN
  // Edges with a rival line beside them, of those the ones whose rival was the object's edge
  // (the pose was corrected), and whether the pose is uncertain: posed, but the image does not
  // vouch for it (too few unambiguous edges, or a rival the pose cannot tell from its edge).
  int ambiguous_edges = 0, corrected_edges = 0;
  bool uncertain = false;
  // Edge-tracked poses: the evidence confidence (0..1, ObjectAcquirer::evidence) the verdict
  // rests on (NaN where not computed).
  double confidence = kNaN;
  // Texture points (texture_points.hpp): those followed into this frame, the inliers of their
  // pose, and whether they vouched for this pose where the outline's evidence did not.
  int texture_followed = 0, texture_inliers = 0;
  bool vouched_by_texture = false;
  // The pose was found again from the keyframe (keyframe.hpp) after a loss, then refined on the
  // edges; the keyframe's matches and the inliers of their pose.
  bool relocalized = false;
  int reloc_matches = 0, reloc_inliers = 0;
  // Spots: which spot is which model point is not decided either (a symmetric or chance
  // reading), so the next frames cannot lean on this one's assignment.
  bool assignment_open = false;
  // The whole frame was searched for the object this frame (object_acquisition.hpp), and the
  // pose came from that search; its figures and time (within detect_ms).
  bool searched = false, found_by_search = false;
  AcquisitionStats search;
  double search_ms = 0;
  // Of the frame's time in track(): finding the image evidence (corners, the edge image, the
  // moving-edge search), which the pipeline reports as detection.
  double detect_ms = 0, detect_cpu_ms = 0;
};

// Wall and thread-CPU time of the calls it runs, summed.
class DetectionClock {
 public:
  template <typename F>
  void run(F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_ms();
    f();
    wall_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                   .count();
    cpu_ms += thread_cpu_ms() - c0;
  }
  static double thread_cpu_ms() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
  }
  double wall_ms = 0, cpu_ms = 0;
};

class ObjectTracker {
 public:
  // assumed_noise_px > 0: each frame's edge lines get NLL's predicted error (Ansar & Daniilidis
  // 2003 sec. 3.1) at this noise on their endpoints (lines in general directions only).
  ObjectTracker(const detect::TargetModel& model, const TrackingOptions& tracking,
                const Camera& camera, double assumed_noise_px = 0);
  // The state before the first frame: the tracking options' initial pose (if any), no velocity.
  TargetState initial_state() const;
  // One frame: the target's state (the pose stage's; an empty state is the initial one),
  // predicted from, then updated with the accepted pose or the miss; the unlabeled points its
  // detector found (pixels) and, for edges, the grey frame (only the part around the
  // predicted object is smoothed and searched). With the frame and no points, a corners target
  // finds its corners itself, around the predicted object. Without a pose to start from (no
  // initial pose, or a frame missed before this one), the whole frame is searched
  // (object_acquisition.hpp) and a hypothesis is taken only when it is confirmed on the edges.
  ObjectTrack track(TargetState& state, const std::vector<cv::Point2d>& points_px,
                    const cv::Mat* gray);
  // Set-up, on the thread that will track, for frames of `frame` size: runs the whole-frame
  // search's image steps once on a blank frame. The first run of OpenCV's corner detector and
  // of the gradient image in a thread costs 4-5 ms more than later runs (first touch of their
  // ~8 MB of working memory: the allocator keeps it for the thread's later frames); prepared,
  // the first searched frame costs what any other does. Optional: without it, that frame is
  // slower, nothing else changes.
  void prepare(cv::Size frame) const;
  // How far a grey frame vouches for a pose of the object: its outline's evidence beyond chance
  // (ObjectAcquirer::evidence), the score a tracked frame's verdict rests on. Models without
  // faces (spots) have no outline: all zero.
  ObjectAcquirer::Evidence pose_evidence(const cv::Mat& gray, const Pose& pose) const;
  // An edge-tracked pose's first-order covariance (core/pose_covariance.hpp,
  // edge_pose_covariance): from its edge points' distances to their projected model edges (the
  // edges' parts in front of the camera, as the fit uses them), at the noise their residual shows
  // over its N - 6 degrees of freedom, never below min_noise_px; that noise (pixels) in
  // *noise_px. Nullopt without edges or where the edges do not fix the pose.
  std::optional<Mat6> edge_covariance(const Pose& pose,
                                      const std::vector<detect::EdgeObservation>& observed,
                                      const std::vector<int>& ids, double min_noise_px,
                                      double* noise_px) const;

 private:
  // Tracking from the state's last pose (and its velocity).
  ObjectTrack follow(const TargetState& state, const std::vector<cv::Point2d>& points_px,
                     const cv::Mat* gray, DetectionClock& detection,
                     const std::vector<TexturePoint>& followed, const TexturePose& texture) const;
  // The texture's part of the verdict on an edge pose (or, with none, its own pose).
  void weigh_texture(const cv::Mat& gray, const std::vector<TexturePoint>& followed,
                     const TexturePose& texture, ObjectTrack& best) const;
  // After the frame's verdict: the points kept, dropped or seeded.
  void update_texture(TargetState& state, const cv::Mat& gray, const ObjectTrack& result,
                      const std::vector<TexturePoint>& followed) const;
  bool uses_texture() const;
  // Every model point in front of the camera and margin_px inside an image of `size` at `pose`.
  bool inside_image(const Pose& pose, cv::Size size, double margin_px) const;
  // The whole-frame search and its confirmation.
  // spent_ms: time this frame's search already took (the relocalization), out of the budget.
  ObjectTrack acquire(const TargetState& state, long* cursor,
                      const std::vector<cv::Point2d>& points_px, const cv::Mat* gray,
                      DetectionClock& detection, double spent_ms = 0) const;
  ObjectTrack acquire_points(const std::vector<cv::Point2d>& points_px, cv::Size frame,
                             const TargetState& state) const;
  MatchOptions point_match_options() const;
  ObjectTrack acquire_spot_faces(const std::vector<cv::Point2d>& points_px, cv::Size frame,
                                 const TargetState& state) const;
  ObjectTrack follow_spot_faces(const std::vector<cv::Point2d>& points_px, const Pose& prediction,
                                const TargetState& state) const;
  void disambiguate(const detect::EdgeImage& image, const cv::Mat& gray, const TargetState& state,
                    ObjectTrack& r) const;

  ObjectTrack track_points(const std::vector<cv::Point2d>& points_px, const Pose& prediction,
                           const TargetState& state) const;
  ObjectTrack track_edges(const detect::EdgeImage& image, const TargetState& state,
                          const Pose& start,
                          double range_px, DetectionClock& detection) const;
  std::vector<detect::EdgeObservation> observe(const detect::EdgeImage& image, const Pose& pose,
                                               double range_px, std::vector<int>* edge_ids,
                                               int* samples, bool creases,
                                               const std::vector<bool>& before) const;
  bool is_crease(int edge, const std::vector<bool>& seen) const;
  bool within_motion_gate(const Pose& last, const Pose& pose) const;
  // Two poses that put the model in the same place, up to its symmetries.
  bool same_up_to_symmetry(const Pose& a, const Pose& b) const;
  cv::Rect search_region(const std::vector<Pose>& poses, int width, int height) const;
  // Faces seen at a pose, with hysteresis against those seen before (empty: none known).
  std::vector<bool> faces_seen(const Pose& pose, const std::vector<bool>& before) const;
  std::vector<bool> faces_seen(const std::vector<double>& cosines,
                               const std::vector<bool>& before) const;
  PoseResult refine_on_edges(const Pose& from, const std::vector<detect::EdgeObservation>& observed,
                             const std::vector<int>& ids,
                             const std::vector<ImageLine>& lines) const;
  double edges_rms_px(const Pose& pose, const std::vector<detect::EdgeObservation>& observed,
                      const std::vector<int>& ids) const;
  double edge_residual_px(const Pose& pose, const detect::EdgeObservation& o, int edge) const;
  bool in_front(const Pose& pose, int edge, Vec3* a, Vec3* b) const;

  const detect::TargetModel& model_;
  const TrackingOptions& tracking_;
  const Camera& camera_;
  double assumed_noise_px_ = 0;
  // A face counts as seen when its normal is within an angle of the line of sight, with
  // hysteresis: the far edge of a face seen nearly edge-on projects next to its near edge and
  // would be confused with it, or with a shadow beside it, so a face that was not seen needs
  // the tighter angle to appear (TrackingOptions::face_appear_deg / face_disappear_deg).
  double appear_cos_, disappear_cos_;
  bool options_valid_ = true;  // TrackingOptions::is_valid at construction
  struct Edge {
    int a, b;
    std::vector<int> faces;  // adjacent faces
  };
  std::vector<Edge> edges_;  // the edges tracked (none with Edges::none, apart from lines)
  std::vector<Vec3> face_normals_;  // outward, object frame
  Vec3 centre_ = Vec3::Zero();
  ObjectGeometry geometry_;  // every face edge and line, for the whole-frame search
  std::optional<ObjectAcquirer> acquirer_;  // built from geometry_
  // Spot models with faces (a die's pips): which spots a pose shows, the search by faces.
  std::optional<SpotFaces> spot_faces_;
  // The whole-frame search's longest confirmation so far (acquire(): the budget's guard).
  mutable std::chrono::steady_clock::duration longest_confirmation_{};
};

}  // namespace artrack::track
