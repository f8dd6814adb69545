// Rendered sequences of dot targets with exact ground truth, for the tests and dots_bench:
// white dots (discs, drawn as their exact perspective images, supersampled) on a dark plate or
// in free space, among spurious bright spots, over a cluttered background, with defocus blur
// and sensor noise, along a seeded camera path. Everything a sequence shows is drawn from its
// seed, so seeds can be kept apart for development and for checking.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"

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
DotFigures track_dots(const DotSequence& sequence, bool from_first_pose, double budget_ms = 30,
                      bool verbose = false);

}  // namespace artrack::testing
