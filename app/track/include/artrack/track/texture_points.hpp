// Texture points of a printed object: features on its visible faces, each given its model-frame
// position on the face's plane at the pose where it was first seen, and followed from frame to
// frame by pyramidal Lucas-Kanade (Bouguet, "Pyramidal implementation of the Lucas Kanade
// feature tracker", 2000) with a forward-backward check (Kalal, Mikolajczyk and Matas,
// "Forward-backward error", ICPR 2010). ViSP's vpMbKltTracker places its points the same way.
//
// Why: an edge-tracked object's evidence is its outline, and the outline is what a border, an
// occluder or a look-alike takes away first. A print's features are many, spread over the
// faces, and each is a full two-coordinate measurement (an edge point gives one), so the pose
// they give holds where the edges are few or ambiguous. Their weakness is the opposite one: a
// point's model position is only as right as the pose it was seeded at, so points are seeded
// only from poses the image vouched for, and a texture pose is only ever a continuation of a
// vouched track (it never starts one).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"

namespace artrack::track {

struct TexturePoint {
  Vec3 model;         // model frame, on the plane of `face`
  cv::Point2f image;  // where it was last found (pixels)
  int face = -1;
};

// The points a target carries from frame to frame and the grey frame they were last found in.
struct TextureTrack {
  std::vector<TexturePoint> points;
  cv::Mat frame;  // an owned copy of the grey frame `points` were found in
  // Frames in a row the edges' own verdict vouched for (the texture's anchor).
  int edge_vouched_run = 0;
  void clear() {
    points.clear();
    frame.release();
    edge_vouched_run = 0;
  }
};

// The points found again in `gray`: tracked forward from `track.frame`, then back, and kept
// where the backward track returns within kMaxForwardBackwardPx of where it started.
std::vector<TexturePoint> follow_texture(const TextureTrack& track, const cv::Mat& gray);

// The pose the followed points give: OI (Lu, Hager and Mjolsness 2000, lines of sight, eq. 17)
// from `start`, with the points further than kTextureInlierPx from their projection dropped
// (worst first) and the fit repeated. ok: enough inliers, spread over the image, and a share of
// the followed points (TextureOptions).
struct TexturePose {
  bool ok = false;
  Pose pose;
  std::vector<int> inliers;  // indices into the followed points
  double rms_px = 0;
  int followed = 0;
};
TexturePose pose_from_texture(const std::vector<TexturePoint>& followed, const Pose& start,
                              const Camera& camera);

// The faces of a model, as the texture needs them.
struct TextureFaces {
  const std::vector<Vec3>* points = nullptr;
  const std::vector<std::vector<int>>* faces = nullptr;
  const std::vector<Vec3>* normals = nullptr;  // outward, model frame
};

// Adds points at `pose` (one the image vouched for) up to kMaxTexturePoints: Shi-Tomasi corners
// (Shi and Tomasi, "Good features to track", CVPR 1994) inside the seen faces' projections, at
// least kFaceMarginPx inside the object's outline (a window across it would follow the
// background) and kBorderMarginPx inside the image, each placed on the nearest seen face its
// line of sight meets (a non-convex model's faces hide each other). Then `track.frame` is
// `gray`.
void seed_texture(TextureTrack& track, const cv::Mat& gray, const Pose& pose,
                  const std::vector<bool>& seen, const TextureFaces& model, const Camera& camera);

// Places a point found at `point.image` on the nearest seen face its line of sight meets at
// `pose` (model position and face); false where it meets none inside its polygon.
bool place_on_face(TexturePoint& point, const Pose& pose, const std::vector<bool>& seen,
                   const TextureFaces& model, const Camera& camera);

// The smaller principal deviation (pixels) of image positions: how far a set of points spreads
// across its narrower direction (a cluster or a row of points fixes a pose badly about one axis).
double smaller_spread_px(const std::vector<cv::Point2f>& points);

// The seen faces' projections at `pose`, one polygon (pixels) a face; a face with a vertex
// behind the camera or projected implausibly far away is left out. `projected`, if given, gets
// the kept polygons' vertices unrounded.
std::vector<std::vector<cv::Point>> seen_face_polygons(const Pose& pose, const std::vector<bool>& seen,
                                                       const TextureFaces& model, const Camera& camera,
                                                       std::vector<cv::Point2f>* projected = nullptr);

// Where a feature's window lies on the object: `polygons` (their pixels less `origin`) filled
// in a mask of `size`, then shrunk by margin_px. Shared by the texture's Shi-Tomasi seeding
// and the keyframe's ORB features.
cv::Mat face_mask(cv::Size size, std::vector<std::vector<cv::Point>> polygons, cv::Point origin,
                  int margin_px);

// Reprojection distance (pixels) of a point at a pose; +inf behind the camera.
double texture_residual_px(const TexturePoint& p, const Pose& pose, const Camera& camera);

}  // namespace artrack::track
