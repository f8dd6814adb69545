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
  // corner_object: an object seen through its unlabeled corners or blobs (DeMenthon's light
  // sources, a cube's vertices) and its edges: model points, faces (point indices, for
  // visibility and edges), and which detector finds its points.
  std::vector<Vec3> points;
  std::vector<std::vector<int>> faces;
  // True when the faces come from a model file: each is wound counter-clockwise seen from
  // outside, and its normal is taken from that winding. False (faces given in the scene):
  // normals point away from the points' centroid, right for convex objects only.
  bool faces_wound = false;
  enum class PointDetector { corners, bright_blobs, dark_blobs };
  PointDetector detector = PointDetector::corners;
  // Lines of the model given directly as point-index pairs (a wireframe, painted lines), in
  // addition to the faces' edges. How the object is tracked (its initial pose, gates, which of
  // points and edges are used) is the tracking library's (artrack/track/tracking.hpp).
  std::vector<std::array<int, 2>> lines;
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

// Corner k of a tag of edge `size` in its own frame (libapriltag's p[k]; docs/DESIGN.md).
Vec3 tag_corner(double size, int k);
// Chessboard inner corners in the board frame, in OpenCV's order (row-major, z = 0).
std::vector<Vec3> chessboard_points(const TargetModel& model);

// One entry per tag target that has at least one detected tag. tag_family targets give one
// entry per detected id.
std::vector<Correspondences> match_tags(const std::vector<TargetModel>& models,
                                        const std::vector<TagDetection>& detections);

}  // namespace artrack::detect
