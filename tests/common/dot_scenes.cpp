#include "common/dot_scenes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <random>

#include "artrack/core/symmetry.hpp"
#include "artrack/core/synthetic.hpp"

namespace artrack::testing {

namespace {

constexpr double kFocal = 700;
constexpr int kShift = 4;  // fillPoly's fractional bits: vertices to 1/16 px
constexpr double kSub = 1 << kShift;
constexpr double kPipRadius = 0.0035;  // the die's pips, metres (ViSP's: about 7 mm across)

// The die: an 84 mm cube centred on the origin, faces perpendicular to the axes, each with 12
// pips on a centred 4 x 4 grid of pitch 19.73 mm less its inner 4 (the layout measured on ViSP's
// die, data/README.md), listed around the face's border.
constexpr double kDieHalf = 0.042, kPipPitch = 0.01973, kPipOffset = kDieHalf - 1.5 * kPipPitch;
constexpr std::array<std::pair<int, int>, 12> kRing{{{0, 0}, {1, 0}, {2, 0}, {3, 0}, {3, 1}, {3, 2},
                                                      {3, 3}, {2, 3}, {1, 3}, {0, 3}, {0, 2}, {0, 1}}};
struct DieFace {
  Vec3 centre, u, v, normal;  // u x v = normal, outward
};
std::vector<DieFace> die_faces() {
  std::vector<DieFace> faces;
  for (int axis = 0; axis < 3; ++axis)
    for (double sign : {1.0, -1.0}) {
      const Vec3 n = sign * Vec3::Unit(axis);
      const Vec3 u = Vec3::Unit((axis + 1) % 3);
      const Vec3 v = n.cross(u);
      faces.push_back({kDieHalf * n, u, v, n});
    }
  return faces;
}

std::vector<Vec3> model_points(DotTarget target) {
  switch (target) {
    case DotTarget::plate4:
      return {{-0.05, -0.04, 0}, {0.05, -0.04, 0}, {0.05, 0.04, 0}, {-0.05, 0.04, 0}};
    case DotTarget::plate5:
      return {{-0.05, -0.04, 0}, {0.05, -0.04, 0}, {0.05, 0.04, 0}, {-0.05, 0.04, 0},
              {0.012, -0.008, 0}};
    case DotTarget::plate_grid: {
      std::vector<Vec3> grid;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c)
          if (!(r == 2 && c == 3)) grid.emplace_back(-0.045 + 0.03 * c, -0.03 + 0.03 * r, 0);
      return grid;
    }
    case DotTarget::constellation:
      return {{0, 0, 0},       {0.1, 0, 0.01},     {0.02, 0.09, 0},
              {0, 0.01, 0.08}, {0.07, 0.06, 0.05}, {0.05, -0.02, 0.1}};
    case DotTarget::die: {
      std::vector<Vec3> pips;
      for (const DieFace& f : die_faces())
        for (const auto& [i, j] : kRing)
          pips.push_back(f.centre + (-kDieHalf + kPipOffset + i * kPipPitch) * f.u +
                         (-kDieHalf + kPipOffset + j * kPipPitch) * f.v);
      return pips;
    }
  }
  return {};
}

cv::Point to_fixed(const Vec2& p) {
  return {static_cast<int>(std::lround(p.x() * kSub)), static_cast<int>(std::lround(p.y() * kSub))};
}

// A disc of `radius` around `centre` in the plane spanned by u, v (target frame), as the
// polygon of its perspective image; false when any of it is behind the camera.
bool disc_polygon(const Camera& camera, const Pose& pose, const Vec3& centre, const Vec3& u,
                  const Vec3& v, double radius, std::vector<cv::Point>* out) {
  out->clear();
  for (int k = 0; k < 48; ++k) {
    const double a = 2 * M_PI * k / 48;
    const Vec3 q = pose * (centre + radius * (std::cos(a) * u + std::sin(a) * v));
    if (!(q.z() > 0.01)) return false;
    out->push_back(to_fixed(camera.project(q)));
  }
  return true;
}

}  // namespace

std::string to_string(DotTarget target) {
  switch (target) {
    case DotTarget::plate4: return "plate4";
    case DotTarget::plate5: return "plate5";
    case DotTarget::plate_grid: return "plate_grid";
    case DotTarget::constellation: return "constellation";
    case DotTarget::die: return "die";
  }
  return "?";
}

DotModel dot_model(DotTarget target, double dot_radius) {
  DotModel m;
  m.target = target;
  m.points = model_points(target);
  m.flat = target != DotTarget::constellation && target != DotTarget::die;
  const bool die = target == DotTarget::die;
  m.dot_radius = die ? kPipRadius : dot_radius;
  if (die) {
    const std::vector<DieFace> faces = die_faces();
    for (size_t f = 0; f < faces.size(); ++f) {
      std::vector<int> ring;
      for (size_t k = 0; k < kRing.size(); ++k) ring.push_back(static_cast<int>(f * kRing.size() + k));
      m.faces.push_back(ring);
      const DieFace& d = faces[f];
      m.drawn.push_back({d.centre - kDieHalf * (d.u + d.v), d.u, d.v, d.normal, 2 * kDieHalf,
                         2 * kDieHalf, ring});
    }
    m.symmetries = cube_symmetries(Vec3::Zero());
  } else if (m.flat) {
    // The dark plate, 2 cm round the dots (render_dots draws the same).
    Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);
    for (const Vec3& p : m.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    DotFace plate{Vec3(lo.x() - 0.02, lo.y() - 0.02, 0), Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ(),
                  hi.x() - lo.x() + 0.04, hi.y() - lo.y() + 0.04, {}};
    for (size_t i = 0; i < m.points.size(); ++i) plate.dots.push_back(static_cast<int>(i));
    m.drawn.push_back(plate);
  }
  return m;
}

DotsShown dots_shown(const DotModel& model, const Camera& camera, cv::Size size, const Pose& pose) {
  DotsShown out;
  bool visible = true;
  auto inside = [&](const Vec2& c, double radius_px) {
    return c.x() > radius_px + 2 && c.x() < size.width - radius_px - 2 && c.y() > radius_px + 2 &&
           c.y() < size.height - radius_px - 2;
  };
  if (model.target == DotTarget::die) {
    // The faces within 65 degrees of the line of sight (the tracker's face_appear_deg), none
    // reaching behind the camera.
    bool any = false;
    const std::vector<DieFace> faces = die_faces();
    for (size_t fc = 0; fc < faces.size(); ++fc) {
      const DieFace& face = faces[fc];
      const Vec3 c = pose * face.centre;
      const double cosine = -(pose.rotation * face.normal).dot(c.normalized());
      if (!(cosine > 0)) continue;
      bool front = true;
      for (const auto& [a, b] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}})
        front &= front && (pose * (face.centre + kDieHalf * (a * face.u + b * face.v))).z() > 0.01;
      if (!front) continue;
      const bool seen = cosine > std::cos(65 * M_PI / 180);
      any |= seen;
      if (!seen) continue;
      for (size_t k = 0; k < kRing.size(); ++k) {
        const int id = static_cast<int>(fc * kRing.size() + k);
        const Vec3 q = pose * model.points[id];
        const double radius_px = camera.fx * model.dot_radius / q.z();
        const bool ok = inside(camera.project(q), radius_px) && radius_px * cosine > 1.0;
        out.scored.push_back(id);
        out.resolved.push_back(ok);
        visible &= ok;
      }
    }
    out.all_in_view = visible && any;
    return out;
  }
  for (size_t id = 0; id < model.points.size(); ++id) {
    const Vec3 q = pose * model.points[id];
    const double radius_px = camera.fx * model.dot_radius / q.z();
    const bool ok =
        inside(camera.project(q), radius_px) &&
        radius_px * std::abs((pose.rotation * Vec3::UnitZ()).z()) > (model.flat ? 1.0 : 0.0) &&
        radius_px >= 1.5;
    out.scored.push_back(static_cast<int>(id));
    out.resolved.push_back(ok);
    visible &= ok;
  }
  out.all_in_view = visible;
  return out;
}

double dot_error_px(const DotModel& model, const Camera& camera, const std::vector<int>& scored,
                    const Pose& truth, const Pose& pose) {
  const Pose identity;
  const std::vector<Pose> images =
      model.symmetries.empty() ? std::vector<Pose>{identity} : model.symmetries;
  double error = std::numeric_limits<double>::infinity();
  for (const Pose& sym : images) {
    double e = 0;
    for (int id : scored) {
      const Vec3& p = model.points[id];
      e += (camera.project(pose * sym * p) - camera.project(truth * p)).norm() /
           static_cast<double>(scored.size());
    }
    error = std::min(error, e);
  }
  return error;
}

DotTracking dot_tracking(const DotModel& m, double budget_ms, long max_bases) {
  DotTracking t;
  t.model.name = "dots";
  t.model.kind = detect::TargetModel::Kind::corner_object;
  t.model.detector = detect::TargetModel::PointDetector::bright_blobs;
  t.model.points = m.points;
  t.model.faces = m.faces;
  t.options.symmetries = m.symmetries;
  if (m.flat) t.options.facing = m.facing;
  t.options.search_budget_ms = budget_ms;
  // Without a clock budget, a count of bases about what 30 ms allows on a quiet machine.
  if (budget_ms <= 0) t.options.search_max_bases = max_bases;
  return t;
}

std::vector<Spot> draw_spots(std::mt19937& rng, int n, cv::Size size) {
  std::uniform_real_distribution<double> unit(0, 1);
  const double w = size.width - 10, h = size.height - 10;
  std::vector<Spot> spots;
  for (int k = 0; k < n; ++k)
    spots.push_back({Vec2(5 + unit(rng) * w, 5 + unit(rng) * h), 1.5 + unit(rng) * 4.5,
                     150 + unit(rng) * 100});
  return spots;
}

void paint_spots(cv::Mat& image, const std::vector<Spot>& spots, const cv::Rect2d& skip) {
  for (const Spot& sp : spots)
    if (!(skip.area() > 0 && skip.contains(cv::Point2d(sp.at.x(), sp.at.y()))))
      cv::circle(image, to_fixed(sp.at), static_cast<int>(sp.radius * kSub),
                 cv::Scalar::all(sp.level), cv::FILLED, cv::LINE_AA, kShift);
}

DotSequence render_dots(const DotScene& scene) {
  DotSequence s;
  s.camera.fx = s.camera.fy = kFocal;
  s.camera.cx = 319.5;
  s.camera.cy = 239.5;
  const DotModel model = dot_model(scene.target, scene.dot_radius);
  s.points = model.points;
  s.flat = model.flat;
  s.facing = model.facing;
  s.faces = model.faces;
  s.symmetries = model.symmetries;
  const bool die = scene.target == DotTarget::die;
  const std::vector<DieFace> faces = die ? die_faces() : std::vector<DieFace>{};
  const double dot_radius = model.dot_radius;
  std::mt19937 rng(scene.seed);
  std::uniform_real_distribution<double> unit(0, 1);

  // The background: smooth random shading with bright and dark blocks (clutter a global
  // threshold cannot separate from dots).
  cv::Mat low(6, 8, CV_32F);
  for (int y = 0; y < low.rows; ++y)
    for (int x = 0; x < low.cols; ++x) low.at<float>(y, x) = static_cast<float>(60 + 120 * unit(rng));
  cv::Mat smooth, background;
  cv::resize(low, smooth, s.size, 0, 0, cv::INTER_CUBIC);
  smooth.convertTo(background, CV_8U);  // antialiased drawing is 8-bit only
  for (int k = 0; k < 5; ++k) {
    const cv::Point a(static_cast<int>(unit(rng) * 600), static_cast<int>(unit(rng) * 440));
    const cv::Point b = a + cv::Point(20 + static_cast<int>(unit(rng) * 160),
                                      20 + static_cast<int>(unit(rng) * 120));
    cv::rectangle(background, a, b, cv::Scalar(k % 2 ? 235 : 30), cv::FILLED);
  }
  // Spurious spots: fixed in the scene (lamps, reflections), each a few pixels across.
  const std::vector<Spot> spots = draw_spots(rng, scene.spurious, s.size);

  // The camera path: around the target at 0.35-0.7 m, tilted 10-55 degrees off its normal,
  // turning and drifting so that the target crosses part of the image.
  const double d0 = 0.35 + 0.2 * unit(rng), d1 = 0.45 + 0.25 * unit(rng);
  const double tilt0 = (10 + 45 * unit(rng)) * M_PI / 180, tilt1 = (10 + 45 * unit(rng)) * M_PI / 180;
  const double az0 = 2 * M_PI * unit(rng), az_speed = (unit(rng) - 0.5) * 0.06;
  const double roll0 = 2 * M_PI * unit(rng), roll_speed = (unit(rng) - 0.5) * 0.05;
  const Vec2 drift0(unit(rng) - 0.5, unit(rng) - 0.5), drift1(unit(rng) - 0.5, unit(rng) - 0.5);
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : s.points) centre += p / static_cast<double>(s.points.size());

  std::normal_distribution<double> noise(0, scene.noise_grey);
  for (int f = 0; f < scene.frames; ++f) {
    const double t = scene.frames > 1 ? static_cast<double>(f) / (scene.frames - 1) : 0;
    const double d = d0 + (d1 - d0) * t, tilt = tilt0 + (tilt1 - tilt0) * t;
    const double az = az0 + az_speed * f;
    const Vec3 eye = centre + d * Vec3(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az),
                                       std::cos(tilt));
    Pose pose = synthetic::look_at(eye, centre);
    const Mat3 roll = rotation_from_rodrigues(Vec3(0, 0, roll0 + roll_speed * f));
    pose.rotation = roll * pose.rotation;
    pose.translation = roll * pose.translation;
    const Vec2 drift = drift0 + (drift1 - drift0) * t;
    pose.translation += Vec3(drift.x() * 0.35 * d, drift.y() * 0.25 * d, 0);
    s.truth.push_back(pose);

    cv::Mat image = background.clone();
    std::vector<cv::Point> polygon;
    if (s.flat) {
      // The dark plate, 2 cm around the dots.
      double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
      for (const Vec3& p : s.points) {
        x0 = std::min(x0, p.x());
        x1 = std::max(x1, p.x());
        y0 = std::min(y0, p.y());
        y1 = std::max(y1, p.y());
      }
      std::vector<cv::Point> plate;
      bool in_front = true;
      for (const Vec3& c : {Vec3(x0 - 0.02, y0 - 0.02, 0), Vec3(x1 + 0.02, y0 - 0.02, 0),
                            Vec3(x1 + 0.02, y1 + 0.02, 0), Vec3(x0 - 0.02, y1 + 0.02, 0)}) {
        const Vec3 q = pose * c;
        in_front &= q.z() > 0.01;
        if (in_front) plate.push_back(to_fixed(s.camera.project(q)));
      }
      if (in_front) cv::fillPoly(image, std::vector<std::vector<cv::Point>>{plate}, cv::Scalar(25),
                                 cv::LINE_AA, kShift);
    }
    paint_spots(image, spots);
    if (die) {
      // The black body: the faces turned to the camera (a convex body: they do not overlap),
      // then the pips of those faces, each a disc in its face's plane.
      for (size_t fc = 0; fc < faces.size(); ++fc) {
        const DieFace& face = faces[fc];
        const Vec3 c = pose * face.centre;
        const double cosine = -(pose.rotation * face.normal).dot(c.normalized());
        if (!(cosine > 0)) continue;
        std::vector<cv::Point> quad;
        bool front = true;
        for (const auto& [a, b] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
          const Vec3 q = pose * (face.centre + kDieHalf * (a * face.u + b * face.v));
          front &= q.z() > 0.01;
          if (front) quad.push_back(to_fixed(s.camera.project(q)));
        }
        if (!front) continue;
        cv::fillPoly(image, std::vector<std::vector<cv::Point>>{quad}, cv::Scalar(25), cv::LINE_AA,
                     kShift);
        for (size_t k = 0; k < kRing.size(); ++k) {
          const int id = static_cast<int>(fc * kRing.size() + k);
          if (disc_polygon(s.camera, pose, s.points[id], face.u, face.v, dot_radius, &polygon))
            cv::fillPoly(image, std::vector<std::vector<cv::Point>>{polygon}, cv::Scalar(235),
                         cv::LINE_AA, kShift);
        }
      }
    }
    for (size_t id = 0; id < s.points.size() && !die; ++id) {
      const Vec3& p = s.points[id];
      Vec3 u = Vec3::UnitX(), v = Vec3::UnitY();
      if (!s.flat) {  // a light source looks the same from every side: a disc facing the camera
        const Mat3 r = pose.rotation.transpose();
        u = r.col(0);
        v = r.col(1);
      }
      if (disc_polygon(s.camera, pose, p, u, v, dot_radius, &polygon))
        cv::fillPoly(image, std::vector<std::vector<cv::Point>>{polygon}, cv::Scalar(235),
                     cv::LINE_AA, kShift);
    }
    DotsShown shown = dots_shown(model, s.camera, s.size, pose);
    s.all_visible.push_back(shown.all_in_view);
    s.scored.push_back(std::move(shown.scored));
    cv::Mat level;
    image.convertTo(level, CV_32F);
    if (scene.blur_px > 0) cv::GaussianBlur(level, level, cv::Size(), scene.blur_px);
    for (int y = 0; y < level.rows; ++y) {
      float* row = level.ptr<float>(y);
      for (int x = 0; x < level.cols; ++x) row[x] += static_cast<float>(noise(rng));
    }
    cv::Mat gray;
    level.convertTo(gray, CV_8U);
    s.gray.push_back(gray);
  }
  return s;
}

}  // namespace artrack::testing

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "artrack/detect/blobs.hpp"
#include "artrack/track/object_tracker.hpp"

namespace artrack::testing {

DotFigures track_dots(const DotSequence& s, bool from_first_pose, double budget_ms,
                      bool verbose, long max_bases) {
  DotModel m;
  m.points = s.points;
  m.flat = s.flat;
  m.facing = s.facing;
  m.faces = s.faces;
  m.symmetries = s.symmetries;
  DotTracking t = dot_tracking(m, budget_ms, max_bases);
  if (from_first_pose) t.options.initial_cam_from_target = s.truth.front();
  track::ObjectTracker tracker(t.model, t.options, s.camera);
  track::TargetState state;
  DotFigures f;
  double total_ms = 0;
  for (size_t k = 0; k < s.gray.size(); ++k) {
    const std::vector<cv::Point2d> blobs = detect::detect_blobs(s.gray[k]);
    const auto t0 = std::chrono::steady_clock::now();
    const track::ObjectTrack r = tracker.track(state, blobs, nullptr);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    total_ms += ms;
    if (r.searched) f.worst_search_ms = std::max(f.worst_search_ms, ms);
    ++f.frames;
    f.in_view += s.all_visible[k];
    // The error of the pose's nearest symmetric image (the identity alone for targets with no
    // declared symmetry), over the dots scored at this frame.
    const double error = r.status == track::TargetStatus::ok
                             ? dot_error_px(m, s.camera, s.scored[k], s.truth[k], r.cam_from_target)
                             : 0;
    if (verbose) {
      int found = 0;
      for (const Vec3& p : s.points) {
        const Vec2 c = s.camera.project(s.truth[k] * p);
        found += std::any_of(blobs.begin(), blobs.end(), [&](const cv::Point2d& b) {
          return std::hypot(b.x - c.x(), b.y - c.y()) < 1.5;
        });
      }
      std::printf("  frame %2zu: %s%s, error %.2f px, rms %.2f px, %s%s, dots found %d/%zu among %zu "
                  "blobs, %.1f ms\n",
                  k, std::string(to_string(r.status)).c_str(), r.uncertain ? " (uncertain)" : "",
                  error, r.rms_px, r.searched ? "searched" : "tracked",
                  r.search.exhausted ? " (exhausted)" : "", found, s.points.size(), blobs.size(), ms);
    }
    if (r.status != track::TargetStatus::ok) continue;
    if (r.uncertain) {
      ++f.uncertain;
      continue;
    }
    ++f.drawn;
    if (error <= kRightPx) {
      ++f.right_drawn;
      f.right_in_view += s.all_visible[k];
      f.worst_right_px = std::max(f.worst_right_px, error);
    }
    if (error > kWrongPx) ++f.wrong_drawn;
  }
  f.mean_ms = f.frames > 0 ? total_ms / f.frames : 0;
  return f;
}

}  // namespace artrack::testing
