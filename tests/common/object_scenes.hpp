// Generated sequences of unlabeled objects with known poses, for object_bench's seeded mode
// (`object_bench --seed S --count N`): everything a sequence shows is drawn from its seed
// (std::mt19937), so a benchmark run on held-out seeds measures what no one tuned to, and a
// failing seed can be rerun alone. Rendered as tests/common/rendered_objects.cpp renders: by
// artrack's own Renderer in a real OSMesa context, composited on a background photo, blurred
// like a lens (and, on the fast path, along the motion).
//
// Each sequence draws an object (a box of random proportions, an L-block, a house: a floor
// slab with a tower standing on it, one model; a die; an open box: a box whose model lacks
// some faces, as ViSP's own .cao models do), a print on its faces, a lighting (per-face light
// factors from flat to strongly shaded), a background photo, a camera path (an orbit; a pan
// taking the object partly or wholly out of one border and back; a fast move with motion
// blur; a flat panel crossing in front) and sometimes a look-alike distractor (a second box
// beside it, a plate under it).
//
// The dot targets (tests/common/dot_scenes.hpp's models, issue 22 item 4) are objects of the
// same library, drawn only when asked for (Library::dots, or Library::all: there a stream of its
// own, seeded by {seed, 22}, decides per seed), so that a seed that draws an edge object draws
// the same sequence whatever the library: a 4-dot and a 5-dot plate (white dots printed on a
// dark plate, 2 cm round them), a 3D constellation of six light sources (drawn as discs
// facing the camera, unlit), and the die as its 72 pips (an 84 mm black cube, 12 white pips a
// face). Their sequences draw the camera, lighting, background photo, path and lens as the
// edge objects' do (from their own stream); their print is "dots" and their distractor
// "spots": 1 to 100 spurious bright spots (dot_scenes' draw_spots) painted on the background
// photo, fixed in the image like it, where an edge object would draw a second box or a plate.
#pragma once

#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"
#include "artrack/detect/targets.hpp"
#include "common/dot_scenes.hpp"

namespace artrack::testing {

// Which objects a seed may draw: the edge objects (the default; the sequences as before the dot
// targets were added), the dot targets alone, or both (4 of 9 seeds a dot target).
enum class Library { objects, dots, all };
// Library::all: whether `seed` draws a dot target (its own stream; the edge objects' draws are
// untouched by it).
bool draws_dot_target(std::uint32_t seed);

struct GeneratedSequence {
  std::uint32_t seed = 0;
  Camera camera;                 // 640 x 480, fx = fy in [600, 800], principal point near centre
  cv::Size size{640, 480};
  std::vector<cv::Mat> gray;     // empty when no OSMesa context could be made
  std::vector<Pose> truth;       // cam_from_object per frame
  // The tracked object: faces wound counter-clockwise seen from outside (faces_wound), as a
  // model file gives them. An open box's model lacks faces the rendered object has.
  detect::TargetModel model;
  // What was drawn: object kind (box, l_block, house, die, open_box), print (plain,
  // quadrants, logo, pips, photo), lighting (flat, soft, strong), path (orbit, pan_left,
  // pan_right, pan_top, pan_bottom, fast, occluder), distractor (none, second_box, plate),
  // and the background photo's file name.
  std::string object, print, light, path, distractor, background;
  // Per frame: the share of the model's visible outline (silhouette edges: between a face
  // turned to the camera and one turned away, or of a single face turned to the camera)
  // inside the image and not behind the occluding panel or the distractor, by projected
  // length, at the true pose; the share inside the image but behind them; occluded: that
  // share is 25 % or more.
  std::vector<double> in_view, hidden;
  std::vector<bool> occluded;
  // A dot target (object plate4, plate5, constellation or dot_die): its model (`model` is then
  // its tracked corner_object of bright_blobs: dot_tracking), and per frame the dots scored at
  // the true pose (dots_shown). For these, in_view and hidden are shares of the scored dots
  // (resolved and not behind the panel; resolved but behind it), not of an outline.
  bool dots = false;
  DotModel dot;
  std::vector<std::vector<int>> scored;
};

// An error message when no background photo is found (empty otherwise); generate_sequence
// then renders on a plain grey background.
std::string background_photos_status();
// The background photos found (paths), in a fixed order.
std::vector<std::string> background_photo_paths();

// draw_frames = false: everything but the frames (gray stays empty), at no rendering cost.
GeneratedSequence generate_sequence(std::uint32_t seed, int frames = 30, bool draw_frames = true,
                                    Library library = Library::objects);

// The truth of frame 0 off by about 2 degrees (about the object's centre) and 4 mm at 0.5 m and
// f = 600 (scaled with the depth and the focal length): rendered_objects' perturbed_first_pose,
// the same few pixels (3-6 px) for any object size and distance.
Pose perturbed_first_pose(const GeneratedSequence& s);

// The outline share (GeneratedSequence::in_view) of `model` at `cam_from_object`; `hidden`
// (optional): the share inside the image but covered, by the image rectangle `panel` (empty:
// none) or by one of `boxes` (axis-aligned, object frame: a distractor) between it and the
// camera. Self-occlusion (a concave model's tower before its plate) is not counted.
double outline_in_view(const detect::TargetModel& model, const Camera& camera, cv::Size size,
                       const Pose& cam_from_object, const cv::Rect2d& panel = {},
                       double* hidden = nullptr, const std::vector<std::array<Vec3, 2>>& boxes = {});

// How far a pose is from frame f's truth (rendered_objects' corner_error_px over the visible
// vertices): the mean distance (pixels) of the projected model vertices to the true ones, over
// the vertices of faces turned to the camera that are in front of it and inside the image at
// the true pose (any vertex inside the image where none is; all where none is inside).
// up_to_symmetry: each true vertex to the nearest projected one.
double visible_corner_error_px(const GeneratedSequence& s, int frame, const Pose& pose,
                               bool up_to_symmetry = false);

// The model's faces seen at a pose: within 65 degrees of the line of sight (the tracker's
// default face_appear_deg), as the texture and keyframe tests place points on them.
std::vector<bool> faces_seen(const GeneratedSequence& s, const Pose& pose);
// The model's outward face normals (model frame, unit length).
std::vector<Vec3> face_normals(const GeneratedSequence& s);

}  // namespace artrack::testing
