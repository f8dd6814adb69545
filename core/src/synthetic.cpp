#include "artrack/core/synthetic.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

namespace artrack::synthetic {

Mat3 random_rotation(Rng& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double u1 = u(rng), u2 = u(rng) * 2 * std::numbers::pi, u3 = u(rng) * 2 * std::numbers::pi;
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(b * std::cos(u3), a * std::sin(u2), a * std::cos(u2),
                             b * std::sin(u3));
  return q.normalized().toRotationMatrix();
}

double clipped_gaussian(Rng& rng, double sigma) {
  if (!(sigma > 0)) return 0.0;
  std::normal_distribution<double> g(0.0, sigma);
  for (;;) {
    const double x = g(rng);
    if (std::abs(x) <= 3 * sigma) return x;
  }
}

namespace {
void observe(Problem& problem, const std::vector<Vec3>& cam_points) {
  problem.image_px.clear();
  problem.image_normalized.clear();
  for (const Vec3& q : cam_points) problem.image_px.push_back(problem.camera.project(q));
}
void normalize(Problem& problem) {
  problem.image_normalized.clear();
  for (const Vec2& px : problem.image_px)
    problem.image_normalized.push_back(problem.camera.normalized_from_pixel(px));
}
}  // namespace

Problem point_simulation(Rng& rng, int n, double sigma_px) {
  Problem problem;
  problem.camera.fx = problem.camera.fy = 1500.0;
  problem.camera.cx = problem.camera.cy = 0.0;
  std::uniform_real_distribution<double> pixel(-500.0, 500.0), depth(20.0, 200.0), unit(-1, 1);
  std::vector<Vec3> cam(n);
  for (auto& q : cam) {
    const double z = depth(rng);
    q = Vec3(pixel(rng) / 1500.0 * z, pixel(rng) / 1500.0 * z, z);
  }
  Vec3 t;
  do {
    t = Vec3(unit(rng), unit(rng), unit(rng)) * 100.0;
  } while (t.norm() >= 100.0);
  const Mat3 r = random_rotation(rng);
  problem.cam_from_object = Pose(r, t);
  const Pose object_from_cam = problem.cam_from_object.inverse();
  for (const Vec3& q : cam) problem.object.push_back(object_from_cam * q);
  observe(problem, cam);
  for (Vec2& px : problem.image_px)
    px += Vec2(clipped_gaussian(rng, sigma_px), clipped_gaussian(rng, sigma_px));
  normalize(problem);
  return problem;
}

Problem object_scene(Rng& rng, int n, double distance_ratio, int noise_level) {
  Problem problem;
  problem.camera.fx = problem.camera.fy = 760.0;
  std::uniform_real_distribution<double> angle(0.0, 2 * std::numbers::pi), in_cube(0.0, 10.0);
  if (n == 8) {
    problem.object = {{0, 0, 0},  {10, 0, 0},  {10, 10, 0},  {0, 10, 0},
                      {0, 0, 10}, {10, 0, 10}, {10, 10, 10}, {0, 10, 10}};
  } else {
    problem.object.push_back(Vec3::Zero());
    while (static_cast<int>(problem.object.size()) < n)
      problem.object.emplace_back(in_cube(rng), in_cube(rng), in_cube(rng));
  }
  const Mat3 r =
      (Eigen::AngleAxisd(angle(rng), Vec3::UnitZ()) * Eigen::AngleAxisd(angle(rng), Vec3::UnitY()) *
       Eigen::AngleAxisd(angle(rng), Vec3::UnitX()))
          .toRotationMatrix();
  problem.cam_from_object = Pose(r, Vec3(0, 0, distance_ratio * 10.0));
  std::vector<Vec3> cam;
  for (const Vec3& p : problem.object) cam.push_back(problem.cam_from_object * p);
  observe(problem, cam);
  const double amplitude = noise_level == 1 ? 1.0 : noise_level == 2 ? 2.0 : 0.0;
  std::uniform_real_distribution<double> jitter(-amplitude, amplitude);
  for (Vec2& px : problem.image_px) {
    px = Vec2(std::round(px.x()), std::round(px.y()));
    if (amplitude > 0) px += Vec2(jitter(rng), jitter(rng));
  }
  normalize(problem);
  return problem;
}

Problem planar_scene(Rng& rng, const std::vector<Vec3>& plane_points, double distance,
                     double max_tilt_rad, double sigma_px) {
  Problem problem;
  problem.camera.fx = problem.camera.fy = 800.0;
  problem.camera.cx = 319.5;
  problem.camera.cy = 239.5;
  problem.object = plane_points;
  std::uniform_real_distribution<double> u(0.0, 1.0), spin(0.0, 2 * std::numbers::pi);
  // The plane's +z faces the camera (towards -z of the camera), tilted by up to max_tilt.
  const double tilt = max_tilt_rad * std::sqrt(u(rng));
  const double azimuth = spin(rng);
  const Vec3 axis(std::cos(azimuth), std::sin(azimuth), 0.0);
  const Mat3 r = Eigen::AngleAxisd(tilt, axis).toRotationMatrix() *
                 Eigen::AngleAxisd(std::numbers::pi, Vec3::UnitX()).toRotationMatrix() *
                 Eigen::AngleAxisd(spin(rng), Vec3::UnitZ()).toRotationMatrix();
  std::uniform_real_distribution<double> offset(-0.15, 0.15);
  problem.cam_from_object = Pose(r, Vec3(offset(rng) * distance, offset(rng) * distance, distance));
  std::vector<Vec3> cam;
  for (const Vec3& p : problem.object) cam.push_back(problem.cam_from_object * p);
  observe(problem, cam);
  for (Vec2& px : problem.image_px)
    px += Vec2(clipped_gaussian(rng, sigma_px), clipped_gaussian(rng, sigma_px));
  normalize(problem);
  return problem;
}

LineProblem line_simulation(Rng& rng, int n, double sigma_px) {
  LineProblem problem;
  problem.camera.fx = problem.camera.fy = 600.0;
  std::uniform_real_distribution<double> xy(-10.0, 10.0), z(10.0, 30.0), unit(-1, 1);
  Vec3 t;
  do {
    t = Vec3(unit(rng), unit(rng), unit(rng)) * 10.0;
  } while (t.norm() >= 10.0);
  problem.cam_from_object = Pose(random_rotation(rng), t);
  const Pose object_from_cam = problem.cam_from_object.inverse();
  const double s = sigma_px / problem.camera.fx;
  for (int i = 0; i < n; ++i) {
    Vec3 a, b;
    do {
      a = Vec3(xy(rng), xy(rng), z(rng));
      b = Vec3(xy(rng), xy(rng), z(rng));
    } while ((a - b).norm() < 5.0);  // segments of some length, as a detector would give
    problem.object.push_back({object_from_cam * a, object_from_cam * b});
    ImageLine line{a.head<2>() / a.z(), b.head<2>() / b.z()};
    line.a += Vec2(clipped_gaussian(rng, s), clipped_gaussian(rng, s));
    line.b += Vec2(clipped_gaussian(rng, s), clipped_gaussian(rng, s));
    problem.image_normalized.push_back(line);
  }
  return problem;
}

std::vector<Vec3> tag_corners(double edge) {
  const double h = edge / 2;
  return {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
}

Pose look_at(const Vec3& eye, const Vec3& target) {
  const Vec3 z = (target - eye).normalized();
  const Vec3 x = z.cross(Vec3::UnitZ()).normalized();
  const Vec3 y = z.cross(x);
  Mat3 object_from_cam;
  object_from_cam << x, y, z;
  return Pose(object_from_cam.transpose(), -object_from_cam.transpose() * eye);
}

}  // namespace artrack::synthetic
