// Seeded synthetic pose problems with ground truth: the protocols of the papers, shared by tests
// and benchmarks (after COLMAP's synthetic-scene generator).
#pragma once

#include <random>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/nll.hpp"
#include "artrack/core/pose.hpp"

namespace artrack::synthetic {

using Rng = std::mt19937_64;

struct Problem {
  Camera camera;
  Pose cam_from_object;                // ground truth
  std::vector<Vec3> object;            // object points
  std::vector<Vec2> image_px;          // observed pixels (with noise)
  std::vector<Vec2> image_normalized;  // the same, normalized (camera has no distortion)
};

// Uniformly distributed rotation (Shoemake's method).
Mat3 random_rotation(Rng& rng);
// Zero-mean Gaussian with deviation sigma, resampled until within +-3 sigma (Ansar & Daniilidis
// 2003 sec. 4.1).
double clipped_gaussian(Rng& rng, double sigma);

// Ansar & Daniilidis 2003 sec. 4.1, Point Simulation 1 and 2: f = 1500, n points in front of the
// camera at distances 20 to 200 inside a 1000 x 1000 image, a random pose with |T| < 100, Gaussian
// pixel noise sigma clipped at 3 sigma. Depths vary as much as the distance.
Problem point_simulation(Rng& rng, int n, double sigma_px);

// DeMenthon & Davis 1995 sec. 14: a 10 cm cube (8 corners; the reference corner at the origin) or n
// random points in it, the reference point on the optical axis at `distance_ratio` x 10 cm, random
// Euler angles, f = 760. noise_level 0: pixel quantization; 1 and 2: plus uniform +-1 / +-2 px.
Problem object_scene(Rng& rng, int n, double distance_ratio, int noise_level);

// Coplanar points (z = 0 in the object frame) seen from `distance` with the plane tilted up to
// `max_tilt_rad` from facing the camera; f = 800, 640 x 480, Gaussian noise sigma_px.
Problem planar_scene(Rng& rng, const std::vector<Vec3>& plane_points, double distance,
                     double max_tilt_rad, double sigma_px);

struct LineProblem {
  Camera camera;
  Pose cam_from_object;
  std::vector<ObjectLine> object;           // segment endpoints in the object frame
  std::vector<ImageLine> image_normalized;  // observed endpoints (with noise), normalized
};

// Ansar & Daniilidis 2003 sec. 4.1, Line Simulation 1 and 2: f = 600, n segments inside a
// 20 x 20 x 20 box in front of the camera (z from 10 to 30), a random pose with |T| < 10,
// Gaussian noise sigma px on the image endpoints, clipped at 3 sigma.
LineProblem line_simulation(Rng& rng, int n, double sigma_px);

// A camera at `eye` (object frame) looking at `target`, its x axis level (normal to the
// object's z): cam_from_object.
Pose look_at(const Vec3& eye, const Vec3& target);

// The four corners of a square tag of edge s, in libapriltag's order (docs/DESIGN.md).
std::vector<Vec3> tag_corners(double edge);

}  // namespace artrack::synthetic
