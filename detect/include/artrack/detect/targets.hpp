// Target models and the correspondences their detections give.
//
// Kinds: a single tag, a board of tags in one plane, tags on the faces of a 3D object (any
// placement per tag, so the points need not be coplanar and POSIT applies), "every tag of a
// family is its own target" (default size plus per-id sizes), and a chessboard (inner corners,
// square size). Units are the scene's (metres in the bundled sample).
#pragma once

#include <array>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "artrack/core/pose.hpp"
#include "artrack/detect/apriltag_detector.hpp"

namespace artrack::detect {

struct TagPlacement {
  int id = 0;
  double size = 0;       // edge of the black square
  Pose target_from_tag;  // where the tag's frame sits in the target's frame
};

struct TargetModel {
  enum class Kind { tags, tag_family, chessboard, corner_object };
  std::string name;
  Kind kind = Kind::tags;
  // tags / tag_family
  std::string family = "tag36h11";
  std::vector<TagPlacement> tags;
  double default_size = 0;      // tag_family
  std::map<int, double> sizes;  // tag_family: per-id sizes
  // chessboard: inner corners and square edge
  int cols = 0, rows = 0;
  double square = 0;
  // corner_object: an object tracked from its unlabeled corners (DeMenthon's light sources, a
  // cube's vertices): model points, faces (point indices, for visibility), the pose of the
  // first frame, the gate around each predicted corner, and the largest reprojection RMS
  // accepted before the frame counts as lost.
  std::vector<Vec3> points;
  std::vector<std::vector<int>> faces;
  // True when the faces come from a model file: each is wound counter-clockwise seen from
  // outside, and its normal is taken from that winding. False (faces given in the scene):
  // normals point away from the points' centroid, right for convex objects only.
  bool faces_wound = false;
  Pose initial_cam_from_target;
  double gate_px = 14;
  double max_rms_px = 3;
  enum class PointDetector { corners, bright_blobs, dark_blobs };
  PointDetector detector = PointDetector::corners;
  // corner_object: track from the points above, and/or from the model's edges (those of its
  // faces) observed in the image as lines, searched within edge_range_px of their predicted
  // place: the outline only (edges between a face seen and one not seen: against the
  // background, where a printed or seamed object has no competing edges), or every edge of a
  // face seen (creases too: plain objects). The pose from the lines: OI with plane constraints
  // from the prediction (NLL's linear solution as the alternative), or NLL's linear solution
  // alone, refined.
  // Lines of the model given directly as point-index pairs (a wireframe, painted lines): always
  // searched (no faces hide them), in addition to the faces' edges.
  std::vector<std::array<int, 2>> lines;
  bool use_points = true;
  enum class Edges { none, outline, all };
  Edges edges = Edges::none;
  double edge_range_px = 7;
  enum class EdgePose { oi, nll };
  EdgePose edge_pose = EdgePose::oi;
  // A face counts as seen when its normal is within face_appear_deg of the line of sight, and
  // stays seen up to face_disappear_deg (ViSP's cube settings: 65 and 75).
  double face_appear_deg = 65, face_disappear_deg = 75;
};

// The object points and pixels of one target in one frame.
struct Correspondences {
  std::string target;  // model name, or "name/id" for tag_family targets
  const TargetModel* model = nullptr;
  int tag_id = -1;  // tag_family targets
  std::vector<Vec3> object;
  std::vector<cv::Point2d> image_px;
  int tags_seen = 0;
};

// Corner k of a tag of edge `size` in its own frame (libapriltag's p[k]; DESIGN.md).
Vec3 tag_corner(double size, int k);
// Chessboard inner corners in the board frame, in OpenCV's order (row-major, z = 0).
std::vector<Vec3> chessboard_points(const TargetModel& model);

// One entry per tag target that has at least one detected tag. tag_family targets give one
// entry per detected id.
std::vector<Correspondences> match_tags(const std::vector<TargetModel>& models,
                                        const std::vector<TagDetection>& detections);

}  // namespace artrack::detect
