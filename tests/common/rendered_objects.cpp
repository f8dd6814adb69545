#include "rendered_objects.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "artrack/core/synthetic.hpp"
#include "artrack/render/composite.hpp"
#include "artrack/render/gl_context.hpp"
#include "artrack/render/renderer.hpp"

namespace artrack::testing {

namespace {

constexpr double kCube = 0.08;

// A face texture: four shades and a disc, dimmed by the face's light factor.
cv::Mat printed_face(double light) {
  cv::Mat face(256, 256, CV_8UC3);
  const int shades[4] = {150, 95, 120, 75};
  for (int q = 0; q < 4; ++q)
    face(cv::Rect((q % 2) * 128, (q / 2) * 128, 128, 128)).setTo(cv::Scalar::all(shades[q] * light));
  cv::circle(face, {90, 170}, 40, cv::Scalar::all(200 * light), -1);
  return face;
}

cv::Mat plain_face(int grey) { return cv::Mat(16, 16, CV_8UC3, cv::Scalar::all(grey)); }

// A solid as the renderer draws it: convex quads (a concave face is drawn as two), each with
// its texture.
struct Quad {
  std::array<Vec3, 4> corners;
  int texture;
};

// A box x0..x1, y0..y1, 0..z1. Faces wound counter-clockwise seen from outside.
detect::TargetModel box_model(const std::string& name, double x0, double x1, double y0, double y1,
                              double z1) {
  detect::TargetModel m;
  m.name = name;
  m.kind = detect::TargetModel::Kind::corner_object;
  m.points = {{x0, y0, 0},  {x1, y0, 0},  {x1, y1, 0},  {x0, y1, 0},
              {x0, y0, z1}, {x1, y0, z1}, {x1, y1, z1}, {x0, y1, z1}};
  m.faces = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  m.faces_wound = true;
  return m;
}

// The cube: 8 cm, its base centred on the origin, z up.
detect::TargetModel cube_model() {
  const double h = kCube / 2;
  return box_model("cube", -h, h, -h, h, kCube);
}

// The beam: 60 cm along x, 8 cm wide and high.
constexpr double kBeam = 0.6, kBeamSide = 0.08;
detect::TargetModel beam_model() {
  return box_model("beam", 0, kBeam, -kBeamSide / 2, kBeamSide / 2, kBeamSide);
}

// The L-block: an L profile in the xz plane, 12 cm long, a 3 cm plate with a 4 cm wide tower
// 9 cm high at x = 0, extruded 6 cm along y (centred). Points 0-5: the profile at y = -3 cm,
// 6-11 at y = +3 cm.
constexpr double kLength = 0.12, kPlate = 0.03, kTowerWidth = 0.04, kTower = 0.09, kDepth = 0.03;
detect::TargetModel l_block_model() {
  detect::TargetModel m;
  m.name = "l_block";
  m.kind = detect::TargetModel::Kind::corner_object;
  const double profile[6][2] = {{0, 0},           {kLength, 0},     {kLength, kPlate},
                                {kTowerWidth, kPlate}, {kTowerWidth, kTower}, {0, kTower}};
  for (double y : {-kDepth, kDepth})
    for (const auto& p : profile) m.points.emplace_back(p[0], y, p[1]);
  m.faces = {{0, 1, 2, 3, 4, 5}, {11, 10, 9, 8, 7, 6}};  // front (y < 0), back
  for (int i = 0; i < 6; ++i) {
    const int j = (i + 1) % 6;
    m.faces.push_back({i, i + 6, j + 6, j});
  }
  m.faces_wound = true;
  return m;
}

}  // namespace

Camera rendered_camera() {
  Camera camera;
  camera.fx = camera.fy = 600;
  camera.cx = 319.5;
  camera.cy = 239.5;
  return camera;
}

const char* scene_name(Scene scene) {
  switch (scene) {
    case Scene::orbit:
      return "orbit";
    case Scene::pan_out:
      return "pan_out";
    case Scene::occluded:
      return "occluded";
    case Scene::on_plate:
      return "on_plate";
    case Scene::l_block:
      return "l_block";
    case Scene::beam:
      return "beam";
    case Scene::edge_on:
      return "edge_on";
  }
  return "";
}

Pose perturbed_first_pose(const RenderedSequence& s) {
  const Pose& t = s.truth.at(0);
  // The beam reaches to 4 cm from the camera, where 2 degrees are 20 px and more: its start is
  // off by a fifth as much.
  const double share = s.name == "beam" ? 0.2 : 1.0;
  return Pose(rotation_from_rodrigues(share * Vec3(0.02, -0.025, 0.01)) * t.rotation,
              t.translation + share * Vec3(0.003, -0.002, 0.002));
}

RenderedSequence render_sequence(Scene scene) {
  RenderedSequence seq;
  seq.name = scene_name(scene);
  seq.camera = rendered_camera();
  seq.model = scene == Scene::l_block ? l_block_model()
              : scene == Scene::beam  ? beam_model()
                                      : cube_model();
  std::string error;
  auto context = render::create_osmesa_context(640, 480, &error);
  if (!context) return seq;
  render::Renderer renderer(*context, seq.camera);
  const double light[8] = {1.0, 0.62, 0.85, 0.74, 0.93, 0.55, 0.8, 0.68};
  std::vector<Quad> solid;
  if (scene == Scene::l_block) {
    // Each model face printed; the two L-shaped faces drawn as two quads each (the plate's part
    // and the tower's), the same texture, so no seam shows between them.
    const auto& p = seq.model.points;
    for (int side = 0; side < 2; ++side) {
      const int o = side * 6;
      const int t = renderer.add_texture(printed_face(light[side]));
      const Vec3 mid(0, p[o].y(), kPlate);  // on the tower's front edge, at the plate's height
      solid.push_back({{p[o + 0], p[o + 1], p[o + 2], mid}, t});
      solid.push_back({{mid, p[o + 3], p[o + 4], p[o + 5]}, t});
    }
    for (size_t f = 2; f < seq.model.faces.size(); ++f) {
      const auto& q = seq.model.faces[f];
      solid.push_back({{p[q[0]], p[q[1]], p[q[2]], p[q[3]]},
                       renderer.add_texture(printed_face(light[f % 8]))});
    }
  } else {
    const auto& p = seq.model.points;
    for (size_t f = 0; f < seq.model.faces.size(); ++f) {
      const auto& q = seq.model.faces[f];
      solid.push_back({{p[q[0]], p[q[1]], p[q[2]], p[q[3]]},
                       renderer.add_texture(printed_face(light[f]))});
    }
  }
  std::vector<Quad> plate;
  if (scene == Scene::on_plate) {
    // 9.2 cm square, 8 mm thick, under the cube: its top a dark strip 6 mm wide around the
    // cube's base, its sides darker still.
    const double w = kCube / 2 + 0.006, z0 = -0.008;
    const int top = renderer.add_texture(plain_face(70)), sides = renderer.add_texture(plain_face(45));
    plate.push_back({{Vec3(-w, -w, 0), Vec3(w, -w, 0), Vec3(w, w, 0), Vec3(-w, w, 0)}, top});
    const Vec3 c[4] = {{-w, -w, 0}, {w, -w, 0}, {w, w, 0}, {-w, w, 0}};
    for (int k = 0; k < 4; ++k) {
      const Vec3 a = c[k], b = c[(k + 1) % 4];
      plate.push_back({{a, b, Vec3(b.x(), b.y(), z0), Vec3(a.x(), a.y(), z0)}, sides});
    }
  }
  std::mt19937 rng(5);
  cv::Mat background(480, 640, CV_8UC3, cv::Scalar::all(205));
  for (int k = 0; k < 12; ++k) {  // clutter: rectangles of other greys, off the object's path
    std::uniform_int_distribution<int> x(0, 600), y(0, 440), g(140, 240);
    const cv::Rect r(x(rng), y(rng), 40, 30);
    if ((r & cv::Rect(170, 90, 300, 300)).empty())
      cv::rectangle(background, r, cv::Scalar::all(g(rng)), -1);
  }
  const Vec3 centre = scene == Scene::l_block ? Vec3(kLength / 2, 0, kTower / 3) : Vec3(0, 0, kCube / 2);
  for (int f = 0; f < kSceneFrames; ++f) {
    // Around the object (0.35 degrees a frame), lower and closer, rolling (0.5 degrees a frame).
    const double a = (scene == Scene::l_block ? -0.9 : 0.6) + (scene == Scene::edge_on ? 0.0244 : 0.006) * f;
    const double r = (scene == Scene::l_block ? 0.55 : 0.50) - 0.002 * f;
    const Vec3 eye = centre + Vec3(r * std::cos(a), r * std::sin(a), 0.34 - kCube / 2 - 0.0015 * f);
    const Pose roll(rotation_from_rodrigues(Vec3(0, 0, 0.0087 * f)), Vec3::Zero());
    Pose cam_from_object = roll * synthetic::look_at(eye, centre);
    if (scene == Scene::beam) {
      // Beside and above the beam, moving along it (5 mm a frame), looking ahead and down at
      // it: the near end stays behind the camera, the far end in view.
      const Vec3 beam_eye(0.12 + 0.005 * f, -0.16, 0.2);
      cam_from_object = synthetic::look_at(beam_eye, Vec3(beam_eye.x() + 0.32, 0.0, 0.02));
    }
    if (scene == Scene::pan_out) {
      const double t = f < 30 ? f / 30.0 : (60 - f) / 30.0;
      cam_from_object =
          Pose(rotation_from_rodrigues(Vec3(0, -0.55 * t, 0)), Vec3::Zero()) * cam_from_object;
    }
    if (scene == Scene::occluded && f > kOccludedTo)
      cam_from_object = Pose(Mat3::Identity(), Vec3(0.08, 0.03, 0)) * cam_from_object *
                        Pose(rotation_from_rodrigues(Vec3(0, 0, 0.44)), Vec3::Zero());
    renderer.begin_frame();
    const bool hidden = scene == Scene::occluded && f >= kOccludedFrom && f <= kOccludedTo;
    if (!hidden) {
      for (const Quad& q : solid) renderer.draw_textured_quad(cam_from_object, q.corners, q.texture, 1.0f);
      for (const Quad& q : plate) renderer.draw_textured_quad(cam_from_object, q.corners, q.texture, 1.0f);
    } else {  // the board: a flat grey panel 20 cm in front of the camera
      renderer.draw_polygon(Pose{}, {{-0.09, -0.07, 0.2}, {0.09, -0.07, 0.2}, {0.09, 0.07, 0.2},
                                     {-0.09, 0.07, 0.2}},
                            {0.45f, 0.42f, 0.40f, 1.0f});
    }
    cv::Mat frame = background.clone();
    render::composite(frame, renderer.finish());
    cv::Mat gray;
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    cv::GaussianBlur(gray, gray, cv::Size(0, 0), 0.7);  // a lens
    seq.gray.push_back(gray);
    seq.truth.push_back(cam_from_object);
  }
  return seq;
}

double corner_error_px(const RenderedSequence& s, int frame, const Pose& pose, bool up_to_symmetry) {
  const Pose& truth = s.truth.at(static_cast<size_t>(frame));
  const auto& pts = s.model.points;
  const cv::Size size = s.gray.empty() ? cv::Size(640, 480) : s.gray.front().size();
  std::vector<Vec3> scored;
  for (const Vec3& p : pts) {
    const Vec3 q = truth * p;
    const Vec2 px = s.camera.project(q);
    if (q.z() > 0.01 && px.x() >= 0 && px.y() >= 0 && px.x() < size.width && px.y() < size.height)
      scored.push_back(p);
  }
  if (scored.empty()) scored = pts;
  return mean_corner_distance_px(s.camera, truth, pose, scored, pts, up_to_symmetry);
}

double mean_corner_distance_px(const Camera& camera, const Pose& truth, const Pose& pose,
                               const std::vector<Vec3>& scored, const std::vector<Vec3>& points,
                               bool up_to_symmetry) {
  double sum = 0;
  for (const Vec3& p : scored) {
    const Vec2 t = camera.project(truth * p);
    if (!up_to_symmetry) {
      sum += (t - camera.project(pose * p)).norm();
      continue;
    }
    double nearest = 1e300;
    for (const Vec3& q : points) nearest = std::min(nearest, (t - camera.project(pose * q)).norm());
    sum += nearest;
  }
  return sum / static_cast<double>(scored.size());
}

std::string to_cao(const detect::TargetModel& model) {
  std::ostringstream out;
  out.precision(9);
  out << "V1\n# points\n" << model.points.size() << "\n";
  for (const Vec3& p : model.points) out << p.x() << " " << p.y() << " " << p.z() << "\n";
  out << "# 3D lines\n0\n# faces from 3D lines\n0\n# faces from points\n" << model.faces.size()
      << "\n";
  for (const auto& f : model.faces) {
    out << f.size();
    for (int i : f) out << " " << i;
    out << "\n";
  }
  out << "# cylinders\n0\n# circles\n0\n";
  return out.str();
}

}  // namespace artrack::testing
