// Finding a corner_object in a whole frame without a prior: at the start of a clip without an
// `initial_pose`, and after every loss.
//
// DeMenthon & Davis 1995 sec. 12's search, made affordable on a frame's worth of corners: a basis
// of four model points is matched to four image points, POSIT on the four (A square, POS exact)
// gives a pose and the deformation G that says whether the four can be a view of the basis at all,
// and the basis's pose predicts the rest of the model, which is then checked against the image.
// Trying every ordered four of the frame's m corners (m^4: 10^8 for 100 corners) is out of
// reach, so the bases are the model's junctions, a vertex and three of its edge neighbours (not
// coplanar), and their image candidates are image junctions: a corner and three corners it is
// joined to by straight intensity edges (the junction's legs are the model edges, which are
// edges in the image wherever the object is seen). A hypothesis is kept when its G is small,
// the junction's edges face the camera at its pose, and the visible model edges it projects
// run along image edges (their support: the share of samples along them with an image
// gradient across them). The tracker (ObjectTracker) refines the best on the edges and takes
// one only when it is confirmed there.
//
// Cost is bounded per frame by AcquisitionOptions::max_bases four-point solves; where a frame
// has more junction candidates, the next frame starts where this one stopped (the search is
// spread over frames).
#pragma once

#include <array>
#include <chrono>
#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"
#include "artrack/detect/targets.hpp"

namespace artrack::track {

// The model as seen by the acquisition (and the tracker): points, faces with their outward
// normals, and the edges of the faces (with the faces beside them) and the model's own lines
// (no faces).
struct ObjectGeometry {
  std::vector<Vec3> points;
  std::vector<std::vector<int>> faces;
  std::vector<Vec3> normals;
  struct Edge {
    int a, b;
    std::vector<int> faces;
  };
  std::vector<Edge> edges;
  // Every model point lies on the inner side of every face's plane (a box, a die; not a house
  // with its tower): no face can then hide another's edge.
  bool convex = true;
};

// A model's geometry: its points and faces, the faces' outward normals (as the tracker orients
// them), and every edge of the faces (with the faces beside it) and of its lines.
ObjectGeometry object_geometry(const detect::TargetModel& model, std::vector<Vec3> normals);

// The near plane (metres in front of the camera): model edges are cut at it, and faces are
// judged by their corners in front of it.
constexpr double kNearPlaneZ = 0.01;

// How squarely each face is seen at a pose: the cosine between its outward normal and the line
// of sight at its corner seen most squarely, of those at least near_z in front of the camera
// (-1 when none is). One number for a small face, and for a large one (a beam the camera moves
// along) the part of it in view rather than a far corner seen edge-on. Positive: the face's
// plane faces the camera (the sign is the same at every point of a plane).
std::vector<double> face_cosines(const ObjectGeometry& geometry, const Pose& pose, double near_z);

// Slivers: faces turned towards the camera but not seen (beyond the face angles of
// tracking.hpp), nearly edge-on. True for those whose image is at most max_width_px wide (twice
// its area over its perimeter).
std::vector<bool> narrow_slivers(const ObjectGeometry& geometry, const Pose& pose,
                                 const Camera& camera, const std::vector<double>& cosines,
                                 const std::vector<bool>& seen, double max_width_px);
// A sliver is narrow up to this width (pixels): about the search range of a crease.
constexpr double kNarrowSliverPx = 4.0;

// What a model edge is at a pose, given its faces' cosines (face_cosines), which faces count as
// seen (cosine above an appear/disappear angle: tracking.hpp's face angles) and which slivers
// are narrow (narrow_slivers):
//  - outline: a line of the model (no faces); a silhouette edge of a face seen (one face seen,
//    the other turned away); and the far edge of a narrow sliver. A face turning towards the
//    camera shows first as a sliver whose far edge, not the near one, is the image's outline:
//    a few pixels from the near edge, within reach of its search, and the stronger step where
//    the face is unlike the background. Searching only the near edge then locks it onto the far
//    one and the pose slides with the sliver as it widens (a rendered cube turning through
//    edge-on: 6 frames 11-25 px off). A wider sliver's own edges are left out, as ViSP leaves
//    out faces beyond its angles: short, foreshortened, and on ViSP's real cube as light as the
//    paper behind them (with them, 16 frames there are posed with the sliver on the wrong side).
//  - sliver: between a face seen and a sliver: not the outline, but the sliver's near side,
//    searched as close as a crease (too close to reach a wide sliver's far edge).
//  - crease: between two faces seen.
//  - hidden: anything else (behind the object, or a wide sliver's own edges).
// An edge of a single face (an open model) is an outline edge only while that face is seen.
enum class EdgeRole { hidden, outline, crease, sliver };
EdgeRole edge_role(const std::vector<int>& edge_faces, const std::vector<double>& cosines,
                   const std::vector<bool>& seen, const std::vector<bool>& narrow);

struct AcquisitionOptions {
  int max_corners = 250;      // the frame's strongest corners taken
  long max_bases = 15000;     // four-point POSITs per frame (the budget)
  double max_deformation = 0.3;  // G of the junction (MatchOptions' default)
  double min_support = 0.6;   // share of the visible edges' samples on image edges
  double min_size_px = 24;    // the hypothesis's image, bounding-box diagonal
  double min_leg_px = 12;     // shortest image edge between two corners
  int max_legs = 10;          // edge neighbours kept per corner
  double min_step = 5;        // grey levels per pixel across an edge

  // Every field in range, the reason naming it ("max_legs must be >= 1 (got 0)").
  bool is_valid(std::string* why = nullptr) const;
};

// A candidate pose and how much of what it predicts the image shows.
struct Hypothesis {
  Pose pose;
  int supported = 0, samples = 0;  // edge samples with image support, of those predicted
  int outside = 0;                 // predicted samples outside the image (not counted above)
  double share() const { return samples > 0 ? static_cast<double>(supported) / samples : 0.0; }
  double in_view() const {
    return samples + outside > 0 ? static_cast<double>(samples) / (samples + outside) : 0.0;
  }
};

struct AcquisitionStats {
  int corners = 0;       // taken from the frame
  int junctions = 0;     // corners with three or more edge neighbours
  long bases = 0;        // four-point POSITs solved
  long deformed_little = 0;  // of those, with G within max_deformation
  int hypotheses = 0;    // passed G, visibility and support
  bool exhausted = false;  // the budget ran out before every junction was tried
};

// The frame's intensity gradient (Sobel on a sigma-1 smoothing, grey levels per pixel), and
// whether an edge crosses a point along a given normal.
class GradientImage {
 public:
  explicit GradientImage(const cv::Mat& gray);
  // Only within `region` of the frame (coordinates stay the frame's; outside it nothing is an
  // edge).
  GradientImage(const cv::Mat& gray, cv::Rect region);
  // An image edge runs through p (within `reach` pixels along the unit normal n): a gradient
  // of at least min_step, mostly along n.
  bool supports(cv::Point2d p, cv::Point2d n, int reach, double min_step) const;
  // A bound on supports() with reach <= kMaskReach, one byte a pixel: bit b of a pixel is set
  // when some pixel within kMaskReach of it (a 5x5 box) has a gradient of at least min_step
  // within 39 degrees (supports()'s angle) of some normal in direction bin b (kMaskBins bins
  // over the half-turn; direction_bin()). A clear bit means supports() is false there: the
  // leg search reads the mask first and the exact test only where it may pass, so it finds
  // the same legs.
  static constexpr int kMaskBins = 8;
  static constexpr int kMaskReach = 2;
  class DirectionMask {
   public:
    // false: supports(p, n, reach <= kMaskReach, min_step) is false for every n in `bin`.
    bool may_support(cv::Point2d p, int bin) const {
      const int x = static_cast<int>(std::floor(p.x + 0.5)) - origin_.x;
      const int y = static_cast<int>(std::floor(p.y + 0.5)) - origin_.y;
      if (x < 0 || y < 0 || x >= bits_.cols || y >= bits_.rows) return true;  // not bounded
      return (bits_.at<uchar>(y, x) >> bin) & 1;
    }

   private:
    friend class GradientImage;
    cv::Mat bits_;  // CV_8U, of the gradient's region
    cv::Point origin_;
  };
  DirectionMask direction_mask(double min_step) const;
  // The bin of a unit normal's direction (taken over the half-turn).
  static int direction_bin(cv::Point2d n);
  int width() const { return size_.width; }   // the frame's
  int height() const { return size_.height; }

 private:
  cv::Mat g_;  // CV_16SC2: 8 x (d/dx, d/dy), of the region
  cv::Point origin_;
  cv::Size size_;
};

class ObjectAcquirer {
 public:
  // seen_cos: a face is taken as seen when the cosine between its normal and the line of
  // sight exceeds this.
  ObjectAcquirer(const ObjectGeometry& geometry, const Camera& camera, double seen_cos,
                 AcquisitionOptions options = {});
  // The model has a junction of three non-coplanar edges (a polyhedron does; a flat model or a
  // bare point set does not, and cannot be acquired this way).
  bool possible() const { return !junctions_.empty(); }
  // The frame's hypotheses, most supported first, near-duplicates merged. corners: the frame's
  // corners (pixels, strongest first). *cursor: where the last frame's search stopped (0 at
  // the start), updated.
  // deadline: where given, the search stops there as it stops at max_bases (exhausted, the
  // next frame going on from where it stopped); the clock is read every few bases and leg rows,
  // so it ends within a fraction of a millisecond of it.
  std::vector<Hypothesis> search(const GradientImage& gradient,
                                 const std::vector<cv::Point2d>& corners, long* cursor,
                                 AcquisitionStats* stats,
                                 const std::chrono::steady_clock::time_point* deadline = nullptr) const;
  // The visible model edges at `pose`, sampled, against the image.
  Hypothesis support(const GradientImage& gradient, const Pose& pose) const;
  // How much of the image edges run on past the ends of the silhouette edges at `pose`: the
  // share of samples just beyond each end (the outer 30 % of the edge's length, extended) that
  // lie on an image edge in the same direction. An object's own corner ends its silhouette
  // edges; where they run on, the image shows a larger object (a print whose seams draw a
  // smaller copy of its outline: a cube printed in quadrants holds a half-size cube at every
  // visible corner, which explains the edges inside it as well as the cube does). 0 with no
  // samples.
  double overrun(const GradientImage& gradient, const Pose& pose) const;
  // How far the image vouches for a pose: the a contrario evidence of its outline (the
  // silhouette edges, which show against any background and under any light, unlike creases).
  // The outline is sampled every few pixels; a sample is observable when it lies in the image,
  // kBorderMarginPx clear of the border (an edge along or beyond the border is unobservable,
  // not missing), and found when an image edge crosses it (supports(): a step of at least 3
  // grey levels a pixel, mostly across the edge, within 1 px). Outline parts hidden behind the
  // model's own nearer faces, and an open model's single-face edges off its projected convex
  // hull, are not sampled. `found` is the share found; `chance` the
  // same share for copies of the same outline shifted beside it (where no object is), which is
  // what clutter alone gives; `confidence` = (found - chance) / (1 - chance), clamped to 0..1:
  // the share of the observable outline the image explains beyond chance (Desolneux, Moisan
  // and Morel's a contrario principle: a structure is meaningful when chance would rarely
  // produce it). `explained` = (found - chance) x observable samples: the length of outline the
  // pose explains, which ranks rival poses of different sizes. The gradient image must cover the
  // shifted copies (kChanceShift below) or they read as empty.
  struct Evidence {
    double found = 0, chance = 0, confidence = 0, explained = 0;
    double in_view = 0;  // observable samples / all outline samples (0 with none)
    int samples = 0;     // observable outline samples
  };
  Evidence evidence(const GradientImage& gradient, const Pose& pose) const;
  // The image rectangle evidence() reads at a pose: the outline's bounding box grown by the
  // largest shift, within the frame.
  cv::Rect evidence_region(const Pose& pose, cv::Size frame) const;
  static constexpr double kBorderMarginPx = 3;
  // The model's rotational symmetries (object_from_object, the identity first): rigid motions
  // that map its points onto its points and its edges onto its edges (a cube has 24). The
  // image cannot tell pose P from P * S; the tracker takes the one closest to the motion so far.
  // Found from the junctions (one mapped onto each other, every leg order); models with more
  // than kMaxSymmetryPoints points are taken as having none.
  const std::vector<Pose>& symmetries() const { return symmetries_; }
  static constexpr size_t kMaxSymmetryPoints = 200;

 private:
  struct Junction {
    int vertex;
    std::array<int, 3> legs;  // model points joined to vertex by edges
    std::array<int, 3> edges;  // those edges
  };
  std::vector<bool> faces_seen(const std::vector<double>& cosines, double min_cos) const;
  // Every edge's role at a pose (edge_role), with the faces seen within seen_cos.
  std::vector<EdgeRole> edge_roles(const Pose& pose, std::vector<bool>* seen) const;
  void find_symmetries();
  const ObjectGeometry& geometry_;
  const Camera& camera_;
  double seen_cos_;
  AcquisitionOptions options_;
  std::vector<Junction> junctions_;
  std::vector<Pose> symmetries_;
};

}  // namespace artrack::track
