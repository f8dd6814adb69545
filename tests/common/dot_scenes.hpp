// Rendered sequences of dot targets with exact ground truth, for the tests and dots_bench:
// white dots (discs, drawn as their exact perspective images, supersampled) on a dark plate or
// in free space, among spurious bright spots, over a cluttered background, with defocus blur
// and sensor noise, along a seeded camera path. Everything a sequence shows is drawn from its
// seed, so seeds can be kept apart for development and for checking.
#pragma once

#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"
#include "artrack/detect/targets.hpp"
#include "artrack/track/tracking.hpp"

namespace artrack::testing {

enum class DotTarget {
  plate4,         // four dots at a rectangle's corners (a half-turn symmetry)
  plate5,         // four at the corners and one off the centre (no symmetry)
  plate_grid,     // a 3 x 4 grid of dots, one removed (no symmetry)
  constellation,  // six light sources in 3D (DeMenthon & Davis 1995 sec. 17's mouse)
  die,            // an 84 mm black cube, 12 white pips on each face (a 4 x 4 grid without its
                  // inner 4, as ViSP's die: data/README.md), symmetric under the cube's 24
                  // rotations; only the faces turned to the camera show
};
std::string to_string(DotTarget target);

struct DotScene {
  DotTarget target = DotTarget::plate5;
  int frames = 40;
  int spurious = 0;          // bright spots besides the target's, anywhere in the frame
  double blur_px = 0.8;      // Gaussian defocus, pixels
  double noise_grey = 3;     // sensor noise, grey levels
  double dot_radius = 0.006; // metres
  unsigned seed = 1;
};

struct DotSequence {
  Camera camera;  // 640 x 480, f = 700
  cv::Size size{640, 480};
  std::vector<Vec3> points;   // the model (dot centres), target frame
  Vec3 facing = Vec3::UnitZ();  // flat targets: the side the dots are printed on
  bool flat = true;
  // The die: its faces (polygons of pip indices, for which pips a pose shows) and its declared
  // symmetries (TrackingOptions::symmetries); empty for the other targets.
  std::vector<std::vector<int>> faces;
  std::vector<Pose> symmetries;
  std::vector<cv::Mat> gray;
  std::vector<Pose> truth;    // cam_from_target per frame
  // Per frame: every dot inside the image and its disc at least 1.5 px in radius (the die:
  // every pip of the faces seen within 65 degrees, and at least one face).
  std::vector<bool> all_visible;
  // The dots scored at each frame (the die: the pips of the faces seen within 65 degrees at
  // the true pose; the others: all).
  std::vector<std::vector<int>> scored;
};

DotSequence render_dots(const DotScene& scene);

// ---- What dots_bench and object_bench's generated mode share (object_scenes.hpp) ----

// A dot target's model: its dots (target frame), the die's faces (pip polygons) and declared
// symmetries (the cube's 24 rotations), and the rectangles a renderer draws it as (a flat
// plate: the plate 2 cm round its dots; the die: its six faces; the constellation: none, its
// light sources are drawn as discs facing the camera).
struct DotFace {
  Vec3 origin, u, v, normal;  // a corner; unit axes along its sides; u x v = normal, outward
  double width = 0, height = 0;  // metres, along u and v
  std::vector<int> dots;         // the dots on it
};
struct DotModel {
  DotTarget target = DotTarget::plate5;
  std::vector<Vec3> points;
  bool flat = true;
  Vec3 facing = Vec3::UnitZ();
  double dot_radius = 0.006;  // metres (the die's pips: 3.5 mm, measured on ViSP's)
  std::vector<std::vector<int>> faces;
  std::vector<Pose> symmetries;
  std::vector<DotFace> drawn;
};
// dot_radius: the plates' and the constellation's (the die's pips keep their measured size).
DotModel dot_model(DotTarget target, double dot_radius = 0.006);

// Which dots a pose shows, and whether every one is in view: the die, the pips of the faces
// turned within 65 degrees of the line of sight (none when a face reaches behind the camera);
// the others, all. resolved[k] for scored[k]: inside the image (its disc clear of the border by
// 2 px) and large enough to find (the disc's foreshortened radius over 1 px; a light source's
// at least 1.5 px). all_in_view: every scored dot resolved (the die: and a face seen).
struct DotsShown {
  std::vector<int> scored;
  std::vector<bool> resolved;
  bool all_in_view = false;
};
DotsShown dots_shown(const DotModel& model, const Camera& camera, cv::Size size, const Pose& pose);

// The mean image distance (pixels) of the `scored` dots at `pose` from their true projections,
// modulo the model's symmetries (the nearest symmetric image: BOP's convention, Hodan et al.
// 2018 sec. 2.2).
double dot_error_px(const DotModel& model, const Camera& camera, const std::vector<int>& scored,
                    const Pose& truth, const Pose& pose);

// The tracker a dot target is followed by: a corner_object of bright_blobs with the model's
// faces, symmetries and facing. budget_ms: the whole-frame search's (search_budget_ms); 0
// bounds it by a count of bases instead (60000, about what 30 ms allows on a quiet machine),
// the same on any machine under any load.
struct DotTracking {
  detect::TargetModel model;
  track::TrackingOptions options;
};
DotTracking dot_tracking(const DotModel& model, double budget_ms, long max_bases = 60'000);

// Spurious bright spots (lamps, reflections), fixed in the image: n of them, radius 1.5-6 px,
// grey 150-250, anywhere in `size`.
struct Spot {
  Vec2 at;
  double radius, level;
};
std::vector<Spot> draw_spots(std::mt19937& rng, int n, cv::Size size);
// Paints them (antialiased, to 1/16 px) into an 8-bit image of any channel count; `skip`: a
// rectangle whose spots are hidden (an occluder before them).
void paint_spots(cv::Mat& image, const std::vector<Spot>& spots, const cv::Rect2d& skip = {});

}  // namespace artrack::testing

namespace artrack::testing {

// A sequence tracked as a corner_object of bright_blobs (the frame's blobs, no initial pose
// unless `from_first_pose`), scored against the truth by the mean image distance of the
// model's dots: right within kRightPx, wrong beyond kWrongPx (the objects' convention). A
// symmetric target (the die) is scored modulo its symmetries: the distance of the pose's
// nearest symmetric image (BOP's convention for symmetric objects).
struct DotFigures {
  int frames = 0, in_view = 0;        // frames; frames with every dot in view
  int drawn = 0, uncertain = 0;       // posed and vouched for; posed but uncertain
  int right_drawn = 0, wrong_drawn = 0;
  int right_in_view = 0;              // in-view frames drawn and right
  double worst_search_ms = 0, mean_ms = 0;  // match time (search or tracking) per frame
  double worst_right_px = 0;          // the worst error among drawn right frames
};
inline constexpr double kRightPx = 2, kWrongPx = 5;

// budget_ms: the whole-frame search's budget (TrackingOptions::search_budget_ms); 0 bounds it
// by a count of bases instead (60000, about what 30 ms allows on a quiet machine), which a
// loaded machine does not change (the tests).
// verbose: a line a frame on stdout (the tracker's status, its error, the dots with a blob
// within 1.5 px).
// max_bases: the count of bases that bounds the search when budget_ms is 0 (a smaller one
// stands for a slower or loaded machine, reproducibly).
DotFigures track_dots(const DotSequence& sequence, bool from_first_pose, double budget_ms = 30,
                      bool verbose = false, long max_bases = 60'000);

}  // namespace artrack::testing
