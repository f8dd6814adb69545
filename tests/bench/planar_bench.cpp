// The planar solver against OpenCV's solvePnP ITERATIVE (a Levenberg-Marquardt minimum of the
// reprojection error) and IPPE_SQUARE, on the same corners (issue 23 item 4).
//
//   visp      : ViSP's rendered AprilTag benchmark (visp-images-data AprilTag/benchmark/640x480),
//               each tag of each family solved from ViSP's own corner files
//               (corners_tagXX_YY.txt), truth cMo_ID.txt; the camera (700, 700, 320, 240) in
//               the corner files' pixel-edge convention (docs/FINDINGS.md, "The pixel
//               convention"). Per tag and per family (worst tag) the ratio
//               (err + 0.05) / (ITERATIVE's err + 0.05) of the rotation error.
//   synthetic : seeded planar_scene problems (a tag's 4 corners, a 5x4 board), noise in the
//               image (Gaussian px on the corners) or in object space (the true points moved
//               by 3D Gaussian noise before projection, the solver given the nominal model),
//               seeds [--seed, --seed + --count).
// Usage: planar_bench [visp] [synthetic --seed S --count N]
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/calib3d.hpp>
#include <string>
#include <vector>

#include "artrack/core/metrics.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/synthetic.hpp"
#include "artrack/detect/apriltag_detector.hpp"

namespace {

using namespace artrack;

const std::string kDir = "/usr/share/visp-images-data/ViSP-images/AprilTag/benchmark/640x480/";

struct Family {
  const char* name;
  const char* file;
};
constexpr Family kFamilies[] = {
    {"tag16h5", "tag16_05"},          {"tagCircle21h7", "tag21_07"},
    {"tag25h9", "tag25_09"},          {"tag36h11", "tag36_11"},
    {"tagStandard41h12", "tag41_12"}, {"tagCustom48h12", "tag48_12"},
    {"tagCircle49h12", "tag49_12"},   {"tagStandard52h13", "tag52_13"}};

Pose true_pose(int id) {
  std::ifstream f(kDir + "cMo_" + std::to_string(id) + ".txt");
  Mat3 r;
  Vec3 t;
  double row[4];
  for (int i = 0; i < 3; ++i) {
    for (double& v : row) f >> v;
    r.row(i) << row[0], row[1], row[2];
    t(i) = row[3];
  }
  return Pose(r, t);
}

// The methods compared, each a pose from (object, pixels, camera).
struct Solved {
  Pose pose;
  bool ok = false;
};

Solved ours(Method method, bool reprojection, const std::vector<Vec3>& object,
            const std::vector<Vec2>& px, const Camera& camera) {
  std::vector<Vec2> normalized;
  for (const Vec2& p : px) normalized.push_back(camera.normalized_from_pixel(p));
  SolveOptions options;
  options.planar.refine_reprojection = reprojection;  // on by default: off is today's before
  const PoseResult r = solve(method, object, normalized, options);
  return {r.cam_from_object, r.ok()};
}

Solved opencv(int flag, const std::vector<Vec3>& object, const std::vector<Vec2>& px,
              const Camera& camera) {
  std::vector<cv::Point3d> o;
  std::vector<cv::Point2d> q;
  for (const Vec3& p : object) o.emplace_back(p.x(), p.y(), p.z());
  for (const Vec2& p : px) q.emplace_back(p.x(), p.y());
  const cv::Matx33d k(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  cv::Mat rvec, tvec, rm;
  Solved s;
  s.ok = cv::solvePnP(o, q, k, cv::noArray(), rvec, tvec, false, flag);
  if (!s.ok) return s;
  cv::Rodrigues(rvec, rm);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) s.pose.rotation(i, j) = rm.at<double>(i, j);
    s.pose.translation(i) = tvec.at<double>(i);
  }
  return s;
}

constexpr int kMethods = 6;
const char* kNames[kMethods] = {"planar",        "planar+reproj", "auto (planar+oi)",
                                "auto+reproj",   "cv IPPE_SQUARE", "cv ITERATIVE"};

// All six on one problem. IPPE_SQUARE needs its own corner order and the square's frame:
// `square` says whether the object is a centred square in (x, y) of the four corners
// (-s/2, s/2), (s/2, s/2), (s/2, -s/2), (-s/2, -s/2), given as `square_order` into object.
std::array<Solved, kMethods> solve_all(const std::vector<Vec3>& object, const std::vector<Vec2>& px,
                                       const Camera& camera, const int* square_order) {
  std::array<Solved, kMethods> s;
  s[0] = ours(Method::planar, false, object, px, camera);
  s[1] = ours(Method::planar, true, object, px, camera);
  s[2] = ours(Method::automatic, false, object, px, camera);
  s[3] = ours(Method::automatic, true, object, px, camera);
  if (square_order) {
    std::vector<Vec3> o;
    std::vector<Vec2> q;
    for (int c = 0; c < 4; ++c) {
      o.push_back(object[square_order[c]]);
      q.push_back(px[square_order[c]]);
    }
    s[4] = opencv(cv::SOLVEPNP_IPPE_SQUARE, o, q, camera);
  } else {
    s[4] = opencv(cv::SOLVEPNP_IPPE, object, px, camera);
  }
  s[5] = opencv(cv::SOLVEPNP_ITERATIVE, object, px, camera);
  return s;
}

double ratio(double err, double peer) { return (err + 0.05) / (peer + 0.05); }

int run_visp() {
  if (!std::filesystem::exists(kDir + "corners_tag36_11.txt")) {
    std::printf("visp-images-data not installed\n");
    return 0;
  }
  const Camera camera{700, 700, 320, 240};
  std::printf("| family | id | planar | planar+reproj | auto | auto+reproj | IPPE_SQUARE | ITERATIVE | "
              "ratio planar / auto / planar+reproj / auto+reproj |\n|---|---|---|---|---|---|---|---|---|\n");
  double worst[4] = {0, 0, 0, 0};
  std::vector<std::string> family_rows;
  for (const Family& fam : kFamilies) {
    std::ifstream f(kDir + "corners_" + fam.file + ".txt");
    const auto pattern = detect::tag_image(fam.name, 0);
    double fworst[4] = {0, 0, 0, 0};
    double fmax[kMethods] = {0};
    int id;
    while (f >> id) {
      std::vector<Vec2> px(4);
      for (Vec2& p : px) f >> p.x() >> p.y();
      // ViSP's corner order: (-s/2, -s/2), (s/2, -s/2), (s/2, s/2), (-s/2, s/2) in its tag
      // frame (fitted: within 0.6 px of the true pose's projection on every tag).
      const double s = (id <= 2 ? 0.25 : 0.125) * pattern->width_at_border / pattern->total_width;
      const double h = s / 2;
      const std::vector<Vec3> object = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
      const int square_order[4] = {3, 2, 1, 0};
      const auto solved = solve_all(object, px, camera, square_order);
      const Pose truth = true_pose(id);
      double err[kMethods];
      for (int m = 0; m < kMethods; ++m) {
        err[m] = solved[m].ok ? rotation_error_rad(truth.rotation, solved[m].pose.rotation) * 180 / M_PI
                              : NAN;
        fmax[m] = std::max(fmax[m], err[m]);
      }
      const double r[4] = {ratio(err[0], err[5]), ratio(err[2], err[5]), ratio(err[1], err[5]),
                           ratio(err[3], err[5])};
      for (int k = 0; k < 4; ++k) {
        fworst[k] = std::max(fworst[k], r[k]);
        worst[k] = std::max(worst[k], r[k]);
      }
      std::printf("| %s | %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f / %.3f / %.3f / %.3f |\n",
                  fam.name, id, err[0], err[1], err[2], err[3], err[4], err[5], r[0], r[1], r[2], r[3]);
    }
    char row[400];
    std::snprintf(row, sizeof row,
                  "| %s | %.3f / %.3f / %.3f / %.3f | %.3f | %.3f / %.3f / %.3f / %.3f |\n", fam.name,
                  fmax[0], fmax[2], fmax[1], fmax[3], fmax[5], fworst[0], fworst[1], fworst[2],
                  fworst[3]);
    family_rows.push_back(row);
  }
  std::printf("\n| family | worst rot. error (deg): planar / auto / planar+reproj / auto+reproj | ITERATIVE | "
              "worst ratio planar / auto / planar+reproj / auto+reproj |\n|---|---|---|---|\n");
  for (const auto& r : family_rows) std::printf("%s", r.c_str());
  std::printf("| all | | | %.3f / %.3f / %.3f / %.3f |\n", worst[0], worst[1], worst[2], worst[3]);
  return 0;
}

std::vector<Vec3> board(int cols, int rows, double pitch) {
  std::vector<Vec3> b;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      b.emplace_back((c - (cols - 1) / 2.0) * pitch, (r - (rows - 1) / 2.0) * pitch, 0);
  return b;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5))];
}

int run_synthetic(uint64_t seed, int count) {
  struct Setup {
    const char* name;
    std::vector<Vec3> points;
    bool object_noise;
    double sigma;  // px (image) or fraction of the target's width (object space)
  };
  const double tag = 10;
  const std::vector<Setup> setups = {
      {"tag, image noise 0.3 px", synthetic::tag_corners(tag), false, 0.3},
      {"tag, image noise 1 px", synthetic::tag_corners(tag), false, 1.0},
      {"5x4 board, image noise 1 px", board(5, 4, 2.5), false, 1.0},
      {"tag, object noise 0.5 %", synthetic::tag_corners(tag), true, 0.005},
      {"5x4 board, object noise 0.5 %", board(5, 4, 2.5), true, 0.005},
  };
  std::printf("seeds %llu-%llu\n\n", static_cast<unsigned long long>(seed),
              static_cast<unsigned long long>(seed + count - 1));
  std::printf("| setup | method | mean rot (deg) | p95 rot | median rot | mean trans (%%) | with the step: better / worse by > 0.01 deg |\n|---|---|---|---|---|---|---|\n");
  for (const Setup& setup : setups) {
    std::vector<double> rot[kMethods], trans[kMethods];
    int worse_planar = 0, worse_auto = 0, better_planar = 0, better_auto = 0, failed[kMethods] = {0};
    for (int i = 0; i < count; ++i) {
      synthetic::Rng rng(seed + i);
      std::uniform_real_distribution<double> distance(30, 120);
      auto p = synthetic::planar_scene(rng, setup.points, distance(rng), 1.2,
                                       setup.object_noise ? 0.0 : setup.sigma);
      if (setup.object_noise) {
        // Each true point moved in 3D (isotropic Gaussian, sigma a share of the target's
        // width); its projection is observed exactly, the solver gets the nominal model.
        double width = 0;
        for (const Vec3& a : setup.points)
          for (const Vec3& b : setup.points) width = std::max(width, (a - b).norm());
        std::normal_distribution<double> g(0.0, setup.sigma * width);
        for (size_t k = 0; k < p.object.size(); ++k) {
          const Vec3 moved = p.object[k] + Vec3(g(rng), g(rng), g(rng));
          const Vec3 c = p.cam_from_object * moved;
          p.image_px[k] = Vec2(p.camera.fx * c.x() / c.z() + p.camera.cx,
                               p.camera.fy * c.y() / c.z() + p.camera.cy);
        }
      }
      const auto solved = solve_all(p.object, p.image_px, p.camera, nullptr);
      double err[kMethods];
      for (int m = 0; m < kMethods; ++m) {
        if (!solved[m].ok) {
          ++failed[m];
          err[m] = NAN;
          continue;
        }
        err[m] = rotation_error_rad(p.cam_from_object.rotation, solved[m].pose.rotation) * 180 / M_PI;
        rot[m].push_back(err[m]);
        trans[m].push_back(100 * relative_translation_error(p.cam_from_object.translation,
                                                            solved[m].pose.translation));
      }
      if (err[1] > err[0] + 0.01) ++worse_planar;
      if (err[3] > err[2] + 0.01) ++worse_auto;
      if (err[1] < err[0] - 0.01) ++better_planar;
      if (err[3] < err[2] - 0.01) ++better_auto;
    }
    for (int m = 0; m < kMethods; ++m) {
      double mr = 0, mt = 0;
      for (double x : rot[m]) mr += x / static_cast<double>(rot[m].size());
      for (double x : trans[m]) mt += x / static_cast<double>(trans[m].size());
      char worse[64] = "";
      if (m == 1) std::snprintf(worse, sizeof worse, "%d / %d of %d", better_planar, worse_planar, count);
      if (m == 3) std::snprintf(worse, sizeof worse, "%d / %d of %d", better_auto, worse_auto, count);
      std::printf("| %s | %s%s | %.4f | %.4f | %.4f | %.3f | %s |\n", setup.name,
                  m == 4 ? "cv IPPE" : kNames[m], failed[m] ? " (failures)" : "", mr,
                  percentile(rot[m], 0.95), percentile(rot[m], 0.5), mt, worse);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  bool visp = false, synth = false;
  uint64_t seed = 1;
  int count = 500;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "visp")) visp = true;
    else if (!std::strcmp(argv[i], "synthetic")) synth = true;
    else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = std::stoull(argv[++i]);
    else if (!std::strcmp(argv[i], "--count") && i + 1 < argc) count = std::stoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: planar_bench [visp] [synthetic --seed S --count N]\n");
      return 2;
    }
  }
  if (!visp && !synth) visp = synth = true;
  if (visp) run_visp();
  if (synth) {
    if (visp) std::printf("\n");
    run_synthetic(seed, count);
  }
  return 0;
}
