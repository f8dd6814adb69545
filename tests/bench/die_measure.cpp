// ViSP's cube/ recording (Debian visp-images-data, GPL-2, read in place): the die's pips
// measured from its images. The die is followed by artrack's edge tracker from the first pose
// of data/visp_die/scene_prior.json (mbt/cube.cao's 84 mm cube); in the frames 0-39 it poses,
// the frame's bright blobs (detect::detect_blobs) are back-projected onto the faces turned to
// the camera (the line of sight through each centroid meets the face's plane inside the face),
// which gives each blob face coordinates (a, b) in millimetres from the face's first corner
// along its two edges. Each face's blobs are then given to the nearest cell of a 4 x 4 grid and
// the grid is fitted by linear least squares per face and axis (a = o_a + i p_a, b = o_b + j
// p_b), with residuals; one layout common to every face seen is fitted the same way. A second
// pass poses every frame on its pips (followed from frame 0's edge pose by
// track::SpotFaces::follow: nearest blobs, OI; Lu, Hager & Mjolsness 2000) and measures again:
// the edge pose's error (about 2 px, 3 mm here) is the larger part of the first pass's
// residuals.
//
//   die_measure [--dir DIR] [--frames N] [--max-angle DEG] [--scene OUT.json]
//     frames 0 .. N-1 (default 80; the edge poses of the first 40 only); faces measured when
//     seen within DEG of the line of sight (default 60);
//     --scene: write the pip model (the measured pitch, centred on every face), as
//     data/visp_die/scene_pips.json holds it
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <optional>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "artrack/core/oi.hpp"
#include "artrack/detect/blobs.hpp"
#include "artrack/detect/calibration.hpp"
#include "artrack/track/object_tracker.hpp"
#include "artrack/track/spot_faces.hpp"
#include "pipeline/scene.hpp"

namespace {

using artrack::Pose;
using artrack::Vec2;
using artrack::Vec3;
const std::string kData = ARTRACK_DATA_DIR;

struct Face {
  Vec3 origin, u, v, normal;  // first corner, unit edges along corners 0->1 and 0->3, outward
  double side = 0;
};

struct Observation {
  int frame, face, i, j;  // grid cell (i along u, j along v)
  double a, b;            // face coordinates, metres
  Vec2 pixel;
};

// Least squares of x = o + k p over the observations' cell indices k.
std::array<double, 2> fit_line(const std::vector<std::pair<int, double>>& samples) {
  double n = 0, sk = 0, sx = 0, skk = 0, skx = 0;
  for (const auto& [k, x] : samples) {
    n += 1;
    sk += k;
    sx += x;
    skk += static_cast<double>(k) * k;
    skx += k * x;
  }
  const double det = n * skk - sk * sk;
  if (!(std::abs(det) > 0)) return {0, 0};
  return {(skk * sx - sk * skx) / det, (n * skx - sk * sx) / det};
}

struct Layout {
  double oa = 0, pa = 0, ob = 0, pb = 0;
  Vec3 point(const Face& f, int i, int j) const {
    return f.origin + (oa + i * pa) * f.u + (ob + j * pb) * f.v;
  }
};

Layout fit_layout(const std::vector<Observation>& obs, int face /* -1: all */) {
  std::vector<std::pair<int, double>> as, bs;
  for (const Observation& o : obs)
    if (face < 0 || o.face == face) {
      as.emplace_back(o.i, o.a);
      bs.emplace_back(o.j, o.b);
    }
  const auto [oa, pa] = fit_line(as);
  const auto [ob, pb] = fit_line(bs);
  return {oa, pa, ob, pb};
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = "/usr/share/visp-images-data/ViSP-images/cube";
  int count = 80;
  std::string scene_out;
  double max_angle_deg = 60;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--dir") && i + 1 < argc) {
      dir = argv[++i];
    } else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) {
      count = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--max-angle") && i + 1 < argc) {
      max_angle_deg = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) {
      scene_out = argv[++i];
    } else {
      std::fprintf(stderr, "usage: die_measure [--dir DIR] [--frames N] [--max-angle DEG] [--scene OUT.json]\n");
      return 2;
    }
  }
  std::vector<cv::Mat> frames;
  for (int f = 0; f < count; ++f) {
    char name[64];
    std::snprintf(name, sizeof name, "/image.%04d.pgm", f);
    cv::Mat gray = cv::imread(dir + name, cv::IMREAD_GRAYSCALE);
    if (gray.empty()) break;
    frames.push_back(gray);
  }
  if (frames.empty()) {
    std::fprintf(stderr, "die_measure: no frames under %s (Debian visp-images-data)\n", dir.c_str());
    return 77;
  }
  std::string error;
  const auto scene = artrack::app::load_scene(kData + "/visp_die/scene_prior.json", &error);
  const auto calib = artrack::detect::load_calibration(kData + "/visp_die/calib.yml", &error);
  if (!scene || !calib) {
    std::fprintf(stderr, "die_measure: %s\n", error.c_str());
    return 2;
  }
  const artrack::detect::TargetModel& cube = scene->targets.at(0).model;
  const artrack::Camera& camera = calib->camera;
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : cube.points) centre += p / static_cast<double>(cube.points.size());
  std::vector<Face> faces;
  for (const auto& f : cube.faces) {
    Face face;
    face.origin = cube.points[f[0]];
    face.side = (cube.points[f[1]] - face.origin).norm();
    face.u = (cube.points[f[1]] - face.origin).normalized();
    face.v = (cube.points[f[3]] - face.origin).normalized();
    Vec3 c = Vec3::Zero();
    for (int k : f) c += cube.points[k] / static_cast<double>(f.size());
    face.normal = (c - centre).normalized();
    faces.push_back(face);
  }

  // The edge track: poses of its first kEdgeFrames frames (within about 2 px of the die's
  // outline by eye; later it slides).
  constexpr size_t kEdgeFrames = 40;
  artrack::track::ObjectTracker tracker(cube, scene->targets.at(0).tracking, camera);
  artrack::track::TargetState state = tracker.initial_state();
  std::vector<std::optional<Pose>> edge_pose(frames.size());
  std::vector<std::vector<cv::Point2d>> blobs(frames.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    const artrack::track::ObjectTrack r = tracker.track(state, {}, &frames[f]);
    // Every posed frame, vouched for or not: the verdict leaves most of these frames uncertain
    // (a rival line beside an edge: the paper's rim under the die), though their poses lie
    // within about 2 px of the die's outline by eye; the second pass refits each on its pips,
    // and the residuals say how well the two agree.
    if (r.status == artrack::track::TargetStatus::ok && f < kEdgeFrames) edge_pose[f] = r.cam_from_target;
    blobs[f] = artrack::detect::detect_blobs(frames[f]);
  }

  // Faces measured: turned to the camera within kMaxAngleDeg (pips at a grazing angle are
  // slivers whose centroids are not the images of their centres).
  const double kMaxAngleDeg = max_angle_deg;
  constexpr double kMarginM = 0.002;  // a centroid's line of sight may meet the plane this far
                                      // outside the face (the pose's error)
  constexpr double kCellGateM = 0.006;  // a blob farther than this from its cell's centre is not a pip
  int inner_blobs = 0;
  auto observe = [&](const std::vector<std::optional<Pose>>& poses, const Layout& guess) {
    inner_blobs = 0;
    std::vector<Observation> obs;
    for (size_t f = 0; f < frames.size(); ++f) {
      if (!poses[f]) continue;
      const Pose& pose = *poses[f];
      for (const cv::Point2d& b : blobs[f]) {
        const Vec2 n = camera.normalized_from_pixel(Vec2(b.x, b.y));
        const Vec3 ray(n.x(), n.y(), 1);
        double best_t = 1e9;
        Observation best{};
        for (size_t k = 0; k < faces.size(); ++k) {
          const Face& face = faces[k];
          const Vec3 nc = pose.rotation * face.normal, oc = pose * face.origin;
          const double cosine = -nc.dot(oc.normalized());
          if (cosine < std::cos(kMaxAngleDeg * M_PI / 180)) continue;
          const double t = nc.dot(oc) / nc.dot(ray);
          if (!(t > 0) || t > best_t) continue;
          const Vec3 x = pose.rotation.transpose() * (t * ray - pose.translation);
          const double a = (x - face.origin).dot(face.u), bb = (x - face.origin).dot(face.v);
          if (a < -kMarginM || a > face.side + kMarginM || bb < -kMarginM || bb > face.side + kMarginM)
            continue;
          const int i = std::clamp(static_cast<int>(std::lround((a - guess.oa) / guess.pa)), 0, 3);
          const int j = std::clamp(static_cast<int>(std::lround((bb - guess.ob) / guess.pb)), 0, 3);
          if (std::hypot(a - (guess.oa + i * guess.pa), bb - (guess.ob + j * guess.pb)) > kCellGateM)
            continue;
          if (i > 0 && i < 3 && j > 0 && j < 3) {  // inside the ring: no pip is printed there
            ++inner_blobs;
            continue;
          }
          best_t = t;
          best = {static_cast<int>(f), static_cast<int>(k), i, j, a, bb, Vec2(b.x, b.y)};
        }
        if (best_t < 1e9) obs.push_back(best);
      }
    }
    return obs;
  };

  static constexpr int kRing[12][2] = {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {3, 1}, {3, 2},
                                       {3, 3}, {2, 3}, {1, 3}, {0, 3}, {0, 2}, {0, 1}};
  // The pip model at a layout: each face's 12 pips around its border, a face of the model.
  auto pip_model = [&](const Layout& l) {
    artrack::detect::TargetModel m;
    m.kind = artrack::detect::TargetModel::Kind::corner_object;
    m.detector = artrack::detect::TargetModel::PointDetector::bright_blobs;
    for (size_t f = 0; f < faces.size(); ++f) {
      std::vector<int> ring;
      for (const auto& c : kRing) {
        ring.push_back(static_cast<int>(m.points.size()));
        m.points.push_back(l.point(faces[f], c[0], c[1]));
      }
      m.faces.push_back(ring);
    }
    return m;
  };
  // The starting guess: a 4 x 4 grid of cells filling the face (pitch side / 4, offset half a
  // pitch), as frame 0 looks; the fit replaces it.
  const double side = faces.front().side;
  Layout layout{side / 8, side / 4, side / 8, side / 4};
  std::vector<std::optional<Pose>> poses = edge_pose;
  int posed = 0;
  for (const auto& p : edge_pose) posed += p.has_value();
  std::printf("die_measure: ViSP cube/ frames 0-%zu, posed by the edge track %d; blobs back-projected "
              "onto faces seen within %.0f deg\n",
              frames.size() - 1, posed, kMaxAngleDeg);
  std::map<int, std::vector<Layout>> per_face_layouts;
  std::vector<Observation> obs;
  for (int pass = 1; pass <= 2; ++pass) {
    obs = observe(poses, layout);
    obs = observe(poses, fit_layout(obs, -1));  // once more, gated by the fitted grid
    layout = fit_layout(obs, -1);
    std::printf("\npass %d (%s):\n", pass,
                pass == 1 ? "edge poses, frames 0-39" : "poses followed on the pips, frames 0-79");
    std::printf("%-6s %7s %5s %8s %8s %8s %8s %9s %9s %s\n", "face", "frames", "pips", "o_a mm",
                "p_a mm", "o_b mm", "p_b mm", "rms mm", "rms px", "cells seen (16 = 4x4)");
    auto report = [&](int face, const char* name) {
      const Layout l = fit_layout(obs, face);
      std::map<int, int> cells;
      std::vector<int> frames_seen;
      double ss = 0, ss_px = 0;
      int n = 0;
      for (const Observation& o : obs) {
        if (face >= 0 && o.face != face) continue;
        ++cells[4 * o.j + o.i];
        frames_seen.push_back(o.frame);
        const double da = o.a - (l.oa + o.i * l.pa), db = o.b - (l.ob + o.j * l.pb);
        ss += da * da + db * db;
        const Vec2 px = camera.project(*poses[o.frame] * l.point(faces[o.face], o.i, o.j));
        ss_px += (px - o.pixel).squaredNorm();
        ++n;
      }
      std::sort(frames_seen.begin(), frames_seen.end());
      frames_seen.erase(std::unique(frames_seen.begin(), frames_seen.end()), frames_seen.end());
      if (n == 0) return;
      std::string seen;
      for (int c = 0; c < 16; ++c) seen += cells.count(c) ? (c % 4 == 0 && c ? "|x" : "x") : (c % 4 == 0 && c ? "|." : ".");
      std::printf("%-6s %7zu %5d %8.2f %8.2f %8.2f %8.2f %9.3f %9.3f %s\n", name, frames_seen.size(), n,
                  1e3 * l.oa, 1e3 * l.pa, 1e3 * l.ob, 1e3 * l.pb, 1e3 * std::sqrt(ss / n),
                  std::sqrt(ss_px / n), seen.c_str());
    };
    for (size_t k = 0; k < faces.size(); ++k) report(static_cast<int>(k), std::to_string(k).c_str());
    report(-1, "all");
    if (pass == 2) break;
    // The pips pose every frame (0-79), followed from frame 0's edge pose on this layout, the
    // same on every face (SpotFaces::follow: each pip shown takes the nearest blob, OI refits):
    // the side faces come into view after frame 40, where the edge track is no longer good.
    artrack::detect::TargetModel model = pip_model(layout);
    const artrack::track::SpotFaces spots(model, artrack::track::SpotFaces::outward_normals(model), {});
    std::optional<Pose> last;
    for (size_t f = 0; f < frames.size(); ++f) {
      poses[f].reset();
      if (!last) last = edge_pose[f];
      if (!last) continue;
      const artrack::track::SpotReading r =
          spots.follow(camera, blobs[f], *last, 6, std::cos(kMaxAngleDeg * M_PI / 180));
      if (!r.ok || static_cast<double>(r.model_ids.size()) < 0.8 * r.expected) {
        last.reset();
        continue;
      }
      poses[f] = last = r.cam_from_target;
    }
  }
  int followed = 0;
  for (const auto& p : poses) followed += p.has_value();
  std::printf("\npass 2 posed %d frames; blobs on a face's inner 4 cells (no pip there): %d\n", followed,
              inner_blobs);
  // The model: the measured pitch (the mean of the two edges'), centred on each face. The
  // differences the fit shows (pitch along the two edges, the grid's centre off the face's) are
  // of the size of what the camera (px = py = 600 is not a calibration of this camera: an
  // aspect error of 1-2 % is not ruled out) and the edge poses (about 2 px, 3 mm) leave open;
  // a centred square grid is what every face's quarter turns, and so the cube's rotations,
  // require.
  const double pitch = (layout.pa + layout.pb) / 2;
  const Layout model_layout{side / 2 - 1.5 * pitch, pitch, side / 2 - 1.5 * pitch, pitch};
  {
    double ss = 0;
    int n = 0;
    for (const Observation& o : obs) {
      const Vec2 px = camera.project(*poses[o.frame] * model_layout.point(faces[o.face], o.i, o.j));
      ss += (px - o.pixel).squaredNorm();
      ++n;
    }
    std::printf("model: pitch %.2f mm, offset %.2f mm from each edge (centred); its RMS on pass 2's "
                "pips at pass 2's poses %.3f px\n",
                1e3 * pitch, 1e3 * model_layout.oa, n ? std::sqrt(ss / n) : 0.0);
  }
  layout = model_layout;
  if (!scene_out.empty()) {
    // The pip model: each face's 12 pips around its border (a polygon, for which pips a pose
    // shows), at the layout common to all faces; the cube's rotations declared.
    std::FILE* out = std::fopen(scene_out.c_str(), "w");
    if (!out) {
      std::fprintf(stderr, "die_measure: cannot write %s\n", scene_out.c_str());
      return 1;
    }
    std::fprintf(out, "{\n \"targets\": [\n  {\n   \"name\": \"die\",\n   \"type\": \"corner_object\",\n"
                      "   \"detector\": \"bright_blobs\",\n   \"symmetry\": \"cube\",\n   \"texture_points\": false,\n"
                      "   \"relocalize\": false,\n   \"points\": [\n");
    for (size_t f = 0; f < faces.size(); ++f)
      for (int k = 0; k < 12; ++k) {
        const Vec3 p = layout.point(faces[f], kRing[k][0], kRing[k][1]);
        std::fprintf(out, "    [%.5f, %.5f, %.5f]%s\n", p.x(), p.y(), p.z(),
                     f + 1 == faces.size() && k == 11 ? "" : ",");
      }
    std::fprintf(out, "   ],\n   \"faces\": [\n");
    for (size_t f = 0; f < faces.size(); ++f) {
      std::fprintf(out, "    [");
      for (int k = 0; k < 12; ++k) std::fprintf(out, "%zu%s", 12 * f + k, k == 11 ? "" : ", ");
      std::fprintf(out, "]%s\n", f + 1 == faces.size() ? "" : ",");
    }
    std::fprintf(out,
                 "   ]\n  }\n ],\n \"objects\": [\n"
                 "  {\"type\": \"box\", \"target\": \"die\", \"size\": [0.084, 0.084, 0.084],"
                 " \"position\": [-0.042, 0.042, 0], \"color\": [0.2, 0.8, 0.3], \"opacity\": 0.25,"
                 " \"edge_color\": [0.1, 1.0, 0.2], \"edge_width\": 2}\n ]\n}\n");
    std::fclose(out);
  }
  return 0;
}
