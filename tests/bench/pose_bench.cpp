// Pose solvers against OpenCV's solvePnP (EPnP, SQPnP, ITERATIVE, IPPE) on the same seeded
// problems in the same run: mean rotation error, mean relative translation error, median time
// per solve, failures. Protocols:
//   point-sim : Ansar & Daniilidis 2003 sec. 4.1 (f = 1500, depths 20-200, |T| < 100, sigma 1.5 px)
//   object    : DeMenthon & Davis 1995 sec. 14 (10 cm cube or n points in it, f = 760, distance
// ratios
//               4 to 40, pixel quantization plus uniform +-1 px)
//   planar    : a 10-unit tag (n = 4) or a 5x4 board (n = 20), f = 800, sigma 1 px
// Usage: pose_bench [--trials N] [--repeats R]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <string>
#include <vector>

#include "artrack/core/metrics.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/synthetic.hpp"

namespace {

using namespace artrack;
using Clock = std::chrono::steady_clock;

struct Stats {
  std::vector<double> rot_deg, trans_rel, time_us;
  int failures = 0;
  int wrong_minimum = 0;  // rotation error above 10 degrees: a different minimum, not noise
};

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}
double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}

// A solver maps a problem to a pose (false on failure); timing wraps the call.
using Solver = std::function<bool(const synthetic::Problem&, Pose&)>;

Solver ours(Method method) {
  return [method](const synthetic::Problem& p, Pose& out) {
    // Normalizing the pixels is part of our timed work (OpenCV does it inside solvePnP).
    std::vector<Vec2> normalized(p.image_px.size());
    for (size_t i = 0; i < normalized.size(); ++i)
      normalized[i] = p.camera.normalized_from_pixel(p.image_px[i]);
    const PoseResult r = solve(method, p.object, normalized);
    out = r.cam_from_object;
    return r.ok();
  };
}

Solver opencv(int flag) {
  return [flag](const synthetic::Problem& p, Pose& out) {
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (const Vec3& x : p.object) object.emplace_back(x.x(), x.y(), x.z());
    for (const Vec2& x : p.image_px) image.emplace_back(x.x(), x.y());
    const cv::Matx33d k(p.camera.fx, 0, p.camera.cx, 0, p.camera.fy, p.camera.cy, 0, 0, 1);
    cv::Mat rvec, tvec;
    bool ok = false;
    try {
      ok = cv::solvePnP(object, image, k, cv::noArray(), rvec, tvec, false, flag);
    } catch (const cv::Exception&) {
      return false;
    }
    if (!ok) return false;
    out = Pose(
        rotation_from_rodrigues(Vec3(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2))),
        Vec3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
    return out.is_finite();
  };
}

void run(const std::vector<synthetic::Problem>& problems, const Solver& solver, int repeats,
         Stats& stats) {
  for (const auto& p : problems) {
    Pose pose;
    bool ok = false;
    const auto start = Clock::now();
    for (int r = 0; r < repeats; ++r) ok = solver(p, pose);
    const auto stop = Clock::now();
    stats.time_us.push_back(std::chrono::duration<double, std::micro>(stop - start).count() /
                            repeats);
    if (!ok) {
      ++stats.failures;
      continue;
    }
    const double er =
        rotation_error_rad(p.cam_from_object.rotation, pose.rotation) * 180 / std::numbers::pi;
    if (!std::isfinite(er)) {
      ++stats.failures;
      continue;
    }
    if (er > 10) ++stats.wrong_minimum;
    stats.rot_deg.push_back(er);
    stats.trans_rel.push_back(
        relative_translation_error(p.cam_from_object.translation, pose.translation));
  }
}

struct Entry {
  std::string name;
  Solver solver;
};

std::map<std::string, double> table(
    const char* title, const std::vector<int>& sizes,
    const std::function<synthetic::Problem(synthetic::Rng&, int)>& make,
    const std::vector<Entry>& entries, int trials, int repeats) {
  std::printf("\n### %s\n\n", title);
  std::printf(
      "| n | method | mean rot (deg) | median rot (deg) | mean trans (%%) | median time (us) | "
      "failed | >10 deg |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  std::map<std::string, double> median_time;  // "method@n"
  for (int n : sizes) {
    synthetic::Rng rng(1000 + n);
    std::vector<synthetic::Problem> problems;
    for (int t = 0; t < trials; ++t) problems.push_back(make(rng, n));
    for (const Entry& e : entries) {
      Stats s;
      run(problems, e.solver, repeats, s);
      const double tm = median(s.time_us);
      median_time[e.name + "@" + std::to_string(n)] = tm;
      std::printf("| %d | %s | %.4f | %.4f | %.3f | %.2f | %d | %d |\n", n, e.name.c_str(),
                  mean(s.rot_deg), median(s.rot_deg), 100 * mean(s.trans_rel), tm, s.failures,
                  s.wrong_minimum);
    }
  }
  return median_time;
}

// A line problem's segment endpoints as a point problem (NPL on the same scenes as NLL).
bool endpoints_as_points(Method method, const synthetic::LineProblem& p, Pose& out) {
  std::vector<Vec3> points;
  std::vector<Vec2> image;
  for (size_t i = 0; i < p.object.size(); ++i) {
    points.push_back(p.object[i].a);
    points.push_back(p.object[i].b);
    image.push_back(p.image_normalized[i].a);
    image.push_back(p.image_normalized[i].b);
  }
  const auto r = solve(method, points, image);
  out = r.cam_from_object;
  return r.ok();
}

void ratio(const char* what, double ours_us, double peer_us, double goal) {
  const double r = peer_us / ours_us;
  std::printf("| %s | %.2f | %.2f | %.1fx | %.0fx | %s |\n", what, ours_us, peer_us, r, goal,
              r >= goal ? "met" : "NOT met");
}

}  // namespace

int main(int argc, char** argv) {
  int trials = 400, repeats = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--trials")) trials = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--repeats")) repeats = std::atoi(argv[i + 1]);
  }
  std::printf("pose_bench: %d problems per row, each solve timed over %d repeats\n", trials,
              repeats);
  const std::vector<Entry> general = {{"posit", ours(Method::posit)},
                                      {"posit+oi", ours(Method::posit_oi)},
                                      {"npl", ours(Method::npl)},
                                      {"npl+oi", ours(Method::npl_oi)},
                                      {"oi", ours(Method::oi)},
                                      {"auto", ours(Method::automatic)},
                                      {"cv EPnP", opencv(cv::SOLVEPNP_EPNP)},
                                      {"cv SQPnP", opencv(cv::SOLVEPNP_SQPNP)},
                                      {"cv ITERATIVE", opencv(cv::SOLVEPNP_ITERATIVE)}};
  const std::vector<int> sizes = {4, 5, 6, 8, 11, 20};

  const auto sim_times = table(
      "Point Simulation (Ansar & Daniilidis 2003 sec. 4.1), sigma 1.5 px", sizes,
      [](synthetic::Rng& rng, int n) { return synthetic::point_simulation(rng, n, 1.5); }, general,
      trials, repeats);

  auto object_scene = [](synthetic::Rng& rng, int n) {
    std::uniform_int_distribution<int> ratio(4, 40);
    return synthetic::object_scene(rng, n, ratio(rng), 1);
  };
  const auto times =
      table("Object-like scenes (DeMenthon & Davis 1995 sec. 14), ratio 4-40, quantized + uniform "
            "+-1 px",
            sizes, object_scene, general, trials, repeats);
  table(
      "Object-like scenes, quantized + uniform +-2 px", {8},
      [](synthetic::Rng& rng, int n) {
        std::uniform_int_distribution<int> ratio(4, 40);
        return synthetic::object_scene(rng, n, ratio(rng), 2);
      },
      general, trials, repeats);

  const std::vector<Entry> planar = {
      {"planar", ours(Method::planar)},       {"planar+oi", ours(Method::planar_oi)},
      {"npl+oi", ours(Method::npl_oi)},       {"auto", ours(Method::automatic)},
      {"cv IPPE", opencv(cv::SOLVEPNP_IPPE)}, {"cv SQPnP", opencv(cv::SOLVEPNP_SQPNP)},
      {"cv EPnP", opencv(cv::SOLVEPNP_EPNP)}, {"cv ITERATIVE", opencv(cv::SOLVEPNP_ITERATIVE)}};
  const auto planar_times = table(
      "Planar targets: tag (n = 4) and 5x4 board (n = 20), f = 800, sigma 1 px", {4, 20},
      [](synthetic::Rng& rng, int n) {
        std::vector<Vec3> points = synthetic::tag_corners(10);
        if (n == 20) {
          points.clear();
          for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 5; ++c) points.emplace_back(c * 2.5, r * 2.5, 0.0);
        }
        std::uniform_real_distribution<double> distance(30, 120);
        return synthetic::planar_scene(rng, points, distance(rng), 1.2, 1.0);
      },
      planar, trials, repeats);

  // Line Simulation 1 and 2 (Ansar & Daniilidis 2003 sec. 4.1): NLL, its OI refinement, and NPL on
  // the same scenes (the segments' endpoints as points, with the same noise).
  std::printf(
      "\n### Line Simulation (Ansar & Daniilidis 2003 sec. 4.1): f = 600, segments in a 20^3 box, "
      "|T| < 10\n\n");
  std::printf(
      "| lines | sigma (px) | method | mean rot (deg) | median rot (deg) | mean trans (%%) | "
      "median time (us) | failed |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const auto& [n, sigma] : std::vector<std::pair<int, double>>{
           {6, 0.5}, {6, 1.5}, {6, 3.0}, {6, 5.0}, {4, 1.5}, {5, 1.5}, {8, 1.5}, {11, 1.5}}) {
    synthetic::Rng rng(2000 + n * 10 + static_cast<int>(sigma * 2));
    std::vector<synthetic::LineProblem> problems;
    for (int t = 0; t < trials; ++t) problems.push_back(synthetic::line_simulation(rng, n, sigma));
    struct LineEntry {
      const char* name;
      std::function<bool(const synthetic::LineProblem&, Pose&)> solve;
    };
    const std::vector<LineEntry> entries = {
        {"nll",
         [](const synthetic::LineProblem& p, Pose& out) {
           const auto r = solve_lines(Method::nll, p.object, p.image_normalized);
           out = r.cam_from_object;
           return r.ok();
         }},
        {"nll+oi",
         [](const synthetic::LineProblem& p, Pose& out) {
           const auto r = solve_lines(Method::nll_oi, p.object, p.image_normalized);
           out = r.cam_from_object;
           return r.ok();
         }},
        {"npl (endpoints)", [](const synthetic::LineProblem& p,
                               Pose& out) { return endpoints_as_points(Method::npl, p, out); }},
        {"npl+oi (endpoints)", [](const synthetic::LineProblem& p, Pose& out) {
           return endpoints_as_points(Method::npl_oi, p, out);
         }}};
    for (const LineEntry& e : entries) {
      std::vector<double> rot, trans, time_us;
      int failed = 0;
      for (const auto& p : problems) {
        Pose pose;
        bool ok = false;
        const auto start = Clock::now();
        for (int r = 0; r < repeats; ++r) ok = e.solve(p, pose);
        time_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - start).count() /
                          repeats);
        if (!ok) {
          ++failed;
          continue;
        }
        rot.push_back(rotation_error_rad(p.cam_from_object.rotation, pose.rotation) * 180 /
                      std::numbers::pi);
        trans.push_back(
            relative_translation_error(p.cam_from_object.translation, pose.translation));
      }
      std::printf("| %d | %.1f | %s | %.4f | %.4f | %.3f | %.2f | %d |\n", n, sigma, e.name,
                  mean(rot), median(rot), 100 * mean(trans), median(time_us), failed);
    }
  }

  std::printf("\n### Speed goals (object-like scenes unless said; planar table for planar)\n\n");
  std::printf(
      "| goal | ours (us) | peer (us) | speed-up | goal | status |\n|---|---|---|---|---|---|\n");
  ratio("posit vs EPnP, n = 8", times.at("posit@8"), times.at("cv EPnP@8"), 25);
  ratio("oi vs ITERATIVE, n = 8 (object-like)", times.at("oi@8"), times.at("cv ITERATIVE@8"), 10);
  ratio("oi vs ITERATIVE, n = 8 (point simulation: random 3D points)", sim_times.at("oi@8"),
        sim_times.at("cv ITERATIVE@8"), 10);
  ratio("posit+oi vs SQPnP, n = 8", times.at("posit+oi@8"), times.at("cv SQPnP@8"), 3);
  ratio("npl vs EPnP, n = 6 (object-like)", times.at("npl@6"), times.at("cv EPnP@6"), 1);
  ratio("npl vs EPnP, n = 6 (point simulation)", sim_times.at("npl@6"), sim_times.at("cv EPnP@6"),
        1);
  ratio("planar vs IPPE, n = 4", planar_times.at("planar@4"), planar_times.at("cv IPPE@4"), 2);
  return 0;
}
