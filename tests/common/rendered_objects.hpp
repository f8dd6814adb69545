// Rendered sequences with known poses for the corner_object tracker's tests and benchmark: each
// shows one way an unlabeled object is hard to follow. Rendered by artrack's own Renderer (a real
// OSMesa context), composited on a cluttered background, blurred like a lens.
//
// The objects are printed like ViSP's puzzle cube: each face split in four shades with a disc,
// dimmed by its own light factor (creases show; the faces carry straight seams parallel to the
// edges, half a face away, that a tracker must not take for edges).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"
#include "artrack/detect/targets.hpp"

namespace artrack::testing {

enum class Scene {
  orbit,     // the camera circles and approaches an 8 cm cube, rolling
  pan_out,   // the same, panning so that the cube slides out by the left edge (frame 30) and back
  occluded,  // a board hides the cube over frames kOccludedFrom..kOccludedTo while it moves
             // 8 cm and turns 25 degrees: it reappears elsewhere
  on_plate,  // the cube stands on a dark plate 6 mm wider on every side: each bottom edge has
             // a parallel plate edge 6-10 px away (a distractor)
  l_block,   // a concave L-shaped block (a plate with a tower at one end), orbited
  beam,      // a 60 cm beam the camera moves along, close: its near end is behind the camera
             // (its long edges cross the near plane) and out of the image
  edge_on,   // the cube orbited fast (1.4 degrees a frame) through the view where a side face
             // is edge-on: a face leaves the view and another enters
};
inline constexpr int kSceneFrames = 60;
inline constexpr int kOccludedFrom = 15, kOccludedTo = 44;

struct RenderedSequence {
  std::string name;
  Camera camera;
  std::vector<cv::Mat> gray;  // empty when no OSMesa context could be made
  std::vector<Pose> truth;    // cam_from_object per frame
  // The tracked object: points and faces wound counter-clockwise seen from outside
  // (faces_wound), as a model file gives them.
  detect::TargetModel model;
};

// 640x480, fx = fy = 600, principal point at the centre (pixel-centre convention).
Camera rendered_camera();
RenderedSequence render_sequence(Scene scene);
const char* scene_name(Scene scene);

// The hand-made first pose of every sequence: the truth of frame 0 off by about 2 degrees and
// 4 mm (the beam, seen from 4 cm to 60 cm: a fifth of that).
Pose perturbed_first_pose(const RenderedSequence& s);

// How far a pose is from frame f's truth: the mean distance (pixels) of the model's projected
// corners to the true ones, over the corners in front of the camera and inside the image at the
// true pose (all of them where none are: a corner behind the camera, or thousands of pixels
// outside, says nothing of the fit). up_to_symmetry: each true corner to the nearest projected
// one (a symmetric object found without a prior may be any of its symmetric poses).
double corner_error_px(const RenderedSequence& s, int frame, const Pose& pose,
                       bool up_to_symmetry = false);

// The mean distance (pixels) of `scored` model points projected at `pose` to the same points at
// `truth`; up_to_symmetry: each true point to the nearest of `points` projected at `pose`.
// corner_error_px's measure, for callers that choose the points themselves.
double mean_corner_distance_px(const Camera& camera, const Pose& truth, const Pose& pose,
                               const std::vector<Vec3>& scored, const std::vector<Vec3>& points,
                               bool up_to_symmetry);

// The model in ViSP's .cao format (V1: points, then faces by point index), for ViSP's tracker.
std::string to_cao(const detect::TargetModel& model);

}  // namespace artrack::testing
