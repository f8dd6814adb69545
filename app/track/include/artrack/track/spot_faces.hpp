// Spot models whose spots lie on faces (a die's pips): which spots a pose shows, and the
// whole-frame search of such a model among a frame's spots.
//
// DeMenthon & Davis 1995 sec. 17 match light sources that are all in view. A die's pips are
// not: only those on faces turned to the camera are seen (one to three faces of a cube), so
// matching the whole model against a frame's spots would ask for pips that cannot be there.
// The search here matches one face's spots at a time (coplanar: the planar minimum-deformation
// search, correspondence.hpp), then lets each reading's pose predict the other faces it shows
// and gathers their spots (nearest spot within the gate, OI on all of them; Lu, Hager &
// Mjolsness 2000), so that the faces beside decide what one face cannot (the planar pose's two
// minima). With declared symmetries (TrackingOptions::symmetries) only one face of each orbit
// is searched, and readings that are symmetric images of each other are one answer.
#pragma once

#include <opencv2/core/types.hpp>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/correspondence.hpp"
#include "artrack/detect/targets.hpp"

namespace artrack::track {

struct SpotReading {
  bool ok = false;
  Pose cam_from_target;
  std::vector<int> model_ids;  // the spots matched: model point index ...
  std::vector<int> image_ids;  // ... and the frame's spot it took
  double rms_px = kNaN;
  int expected = 0;            // the spots the pose shows (visible faces), taken or not
  // The image does not decide: another reading explains as many spots as well and is not a
  // symmetric image of this one, or chance alone explains the face it rests on (the search's
  // false alarms) and no other face adds spots to it.
  bool ambiguous = false;
  int rivals = 0;           // the readings that made it ambiguous
  bool exhausted = false;   // a face's search ran out of its budget
  long bases_tried = 0;
};

class SpotFaces {
 public:
  // model.faces: polygons of spot indices (one face per spot at most), normals: their outward
  // normals in the target frame; symmetries: TrackingOptions::symmetries.
  SpotFaces(const detect::TargetModel& model, std::vector<Vec3> normals,
            std::vector<Pose> symmetries);
  // Outward normals of faces given as point polygons, away from the points' centroid (right
  // for convex models, as the tracker orients faces given in a scene).
  static std::vector<Vec3> outward_normals(const detect::TargetModel& model);

  bool faced() const { return !faces_.empty(); }
  // The spots a pose shows: those of faces whose normal is within acos(min_cos) of the line of
  // sight to the face's centre, and spots on no face.
  std::vector<int> visible(const Pose& cam_from_target, double min_cos) const;
  // The faces searched (one of each orbit under the symmetries).
  const std::vector<int>& searched_faces() const { return searched_; }

  // The spots `pose` shows, each given the nearest frame spot within the gate (at most gate_px,
  // and under half the smallest distance between predicted spots), the pose refitted by OI on
  // those taken, a few rounds: a track from a prediction, robust to spots that are missing.
  SpotReading follow(const Camera& camera, const std::vector<cv::Point2d>& spots_px, Pose pose,
                     double gate_px, double min_cos, const OiOptions& oi = {}) const;

  // The whole frame's spots (pixels). base: the tracker's match options (noise, budget,
  // max_bases); gate_px: how far a predicted spot takes a frame spot when a reading is
  // extended to the other faces it shows; min_cos as for visible(). The budget is shared
  // between the faces searched.
  SpotReading search(const Camera& camera, const std::vector<cv::Point2d>& spots_px,
                     const MatchOptions& base, double gate_px, double min_cos) const;

 private:
  std::vector<Vec3> points_;
  std::vector<std::vector<int>> faces_;
  std::vector<Vec3> normals_, centres_;
  std::vector<int> face_of_;  // per point, its face or -1
  std::vector<Pose> symmetries_;
  std::vector<int> searched_;
  std::vector<std::vector<Pose>> stabilizers_;  // per face, the symmetries that keep it
};

}  // namespace artrack::track
