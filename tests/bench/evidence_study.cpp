// What the tracker's evidence confidence (ObjectTracker::pose_evidence; the verdict's score)
// says about right and wrong poses, to set TrackingOptions::min_confidence from data rather than
// by hand. On the rendered sequences (tests/common/rendered_objects.hpp) the tracker runs from a
// perturbed first pose and without one; each posed frame is classed right (within 2 px of the
// truth, the mean projected-vertex error) or wrong (over 5 px), and its confidence recorded.
// The truth itself and the truth moved off (by 3 to 12 px) are scored too: the confidence the
// right pose gets where the tracker did not find it, and what poses near but off it get.
//
// Prints, per class, the confidence quantiles and, for thresholds 0.30 .. 0.80, the share of
// right poses kept and the wrong poses let through. --csv FILE writes every row.
//
// With --seed S --count N: the generated sequences of object_bench (tests/common/object_scenes.hpp)
// instead.
//
//   evidence_study [--csv FILE] [--scene NAME | --seed S --count N [--frames F]]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "artrack/core/synthetic.hpp"
#include "artrack/track/object_tracker.hpp"
#include "common/object_scenes.hpp"
#include "common/rendered_objects.hpp"

namespace {

using artrack::Pose;
using artrack::Vec3;
constexpr double kRightPx = 2.0, kWrongPx = 5.0;

struct Sample {
  std::string sequence, source;  // source: tracked, tracked_no_prior, truth, off
  int frame = 0;
  double error = 0, confidence = 0, found = 0, chance = 0, in_view = 0;
  bool uncertain = false;
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  std::string csv, only;
  long seed = 0;
  int count = 0, frames = 30;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--csv") && i + 1 < argc) {
      csv = argv[++i];
    } else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
      seed = std::atol(argv[++i]);
    } else if (!std::strcmp(argv[i], "--count") && i + 1 < argc) {
      count = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) {
      frames = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) {
      only = argv[++i];
    } else {
      std::fprintf(stderr, "usage: evidence_study [--csv FILE] [--scene NAME | --seed S --count N [--frames F]]\n");
      return 2;
    }
  }
  std::vector<Sample> rows;
  std::mt19937 rng(11);
  // One sequence: a name, its frames, truth, model and camera, the first pose, and the error.
  struct Clip {
    std::string name;
    artrack::Camera camera;
    const std::vector<cv::Mat>* gray;
    const std::vector<Pose>* truth;
    const artrack::detect::TargetModel* model;
    Pose first;
    std::function<double(int, const Pose&, bool)> error;
  };
  auto study = [&](const Clip& s) {
    for (int prior = 1; prior >= 0; --prior) {
      artrack::track::TrackingOptions tracking;
      tracking.use_points = false;
      tracking.edges = artrack::track::TrackingOptions::Edges::outline;
      tracking.min_confidence = 0;  // every posed frame reported, its score recorded
      tracking.search_budget_ms = 0;  // bounded by bases: the same on any machine
      if (prior) tracking.initial_cam_from_target = s.first;
      artrack::track::ObjectTracker tracker(*s.model, tracking, s.camera);
      artrack::track::TargetState state = tracker.initial_state();
      for (size_t f = 0; f < s.gray->size(); ++f) {
        const cv::Mat& gray = (*s.gray)[f];
        const artrack::track::ObjectTrack t = tracker.track(state, {}, &gray);
        if (t.status == artrack::track::TargetStatus::ok) {
          Sample r{s.name, prior ? "tracked" : "tracked_no_prior", static_cast<int>(f)};
          r.error = s.error(static_cast<int>(f), t.cam_from_target, !prior);
          const auto ev = tracker.pose_evidence(gray, t.cam_from_target);
          r.confidence = ev.confidence;
          r.found = ev.found;
          r.chance = ev.chance;
          r.in_view = ev.in_view;
          r.uncertain = t.uncertain;
          rows.push_back(r);
        }
        if (!prior) continue;
        // The truth, and the truth moved off: a rotation and a translation, scaled so that the
        // error is 3-12 px.
        const Pose& truth = (*s.truth)[f];
        auto scored = [&](const Pose& pose, const char* source) {
          const auto ev = tracker.pose_evidence(gray, pose);
          if (ev.samples == 0) return;
          Sample r{s.name, source, static_cast<int>(f)};
          r.error = s.error(static_cast<int>(f), pose, false);
          r.confidence = ev.confidence;
          r.found = ev.found;
          r.chance = ev.chance;
          r.in_view = ev.in_view;
          rows.push_back(r);
        };
        scored(truth, "truth");
        std::normal_distribution<double> n(0, 1);
        std::uniform_real_distribution<double> target_px(3, 12);
        const Vec3 w(n(rng), n(rng), n(rng)), v(n(rng), n(rng), n(rng));
        Pose off(artrack::rotation_from_rodrigues(0.02 * w) * truth.rotation,
                 truth.translation + 0.004 * v);
        const double e = s.error(static_cast<int>(f), off, false);
        if (e > 0) {
          const double k = target_px(rng) / e;
          off = Pose(artrack::rotation_from_rodrigues(0.02 * k * w) * truth.rotation,
                     truth.translation + 0.004 * k * v);
        }
        scored(off, "off");
      }
    }
  };
  if (count > 0) {
    for (int i = 0; i < count; ++i) {
      const auto g = artrack::testing::generate_sequence(static_cast<std::uint32_t>(seed + i), frames);
      if (g.gray.empty()) {
        std::fprintf(stderr, "evidence_study: no OSMesa context\n");
        return 2;
      }
      Clip c{"seed" + std::to_string(seed + i) + ":" + g.object + "/" + g.print + "/" + g.light + "/" + g.path,
             g.camera, &g.gray, &g.truth, &g.model, artrack::testing::perturbed_first_pose(g),
             [&g](int f, const Pose& p, bool sym) { return artrack::testing::visible_corner_error_px(g, f, p, sym); }};
      study(c);
    }
  } else {
    using artrack::testing::Scene;
    for (Scene scene : {Scene::orbit, Scene::pan_out, Scene::occluded, Scene::on_plate,
                        Scene::l_block, Scene::beam, Scene::edge_on}) {
      if (!only.empty() && only != artrack::testing::scene_name(scene)) continue;
      const artrack::testing::RenderedSequence s = artrack::testing::render_sequence(scene);
      if (s.gray.empty()) {
        std::fprintf(stderr, "evidence_study: no OSMesa context\n");
        return 2;
      }
      Clip c{s.name, s.camera, &s.gray, &s.truth, &s.model, artrack::testing::perturbed_first_pose(s),
             [&s](int f, const Pose& p, bool sym) { return artrack::testing::corner_error_px(s, f, p, sym); }};
      study(c);
    }
  }
  if (!csv.empty()) {
    std::ofstream out(csv);
    out << "sequence,source,frame,error_px,confidence,found,chance,in_view,uncertain\n";
    for (const Sample& r : rows)
      out << r.sequence << "," << r.source << "," << r.frame << "," << r.error << "," << r.confidence
          << "," << r.found << "," << r.chance << "," << r.in_view << "," << r.uncertain << "\n";
  }
  std::vector<double> right, wrong;
  for (const Sample& r : rows) {
    if (r.error <= kRightPx) right.push_back(r.confidence);
    if (r.error > kWrongPx) wrong.push_back(r.confidence);
  }
  std::printf("poses scored: %zu right (<= %.0f px), %zu wrong (> %.0f px)\n", right.size(),
              kRightPx, wrong.size(), kWrongPx);
  std::printf("confidence quantiles   p01    p05    p50    p95    p99    max\n");
  for (auto [name, v] : {std::pair{"right", &right}, std::pair{"wrong", &wrong}})
    std::printf("%-20s %6.3f %6.3f %6.3f %6.3f %6.3f %6.3f\n", name, quantile(*v, 0.01),
                quantile(*v, 0.05), quantile(*v, 0.5), quantile(*v, 0.95), quantile(*v, 0.99),
                quantile(*v, 1.0));
  std::printf("threshold  right kept  wrong passed\n");
  for (double t = 0.3; t <= 0.801; t += 0.05) {
    const auto kept = std::count_if(right.begin(), right.end(), [&](double c) { return c >= t; });
    const auto passed = std::count_if(wrong.begin(), wrong.end(), [&](double c) { return c >= t; });
    std::printf("%9.2f  %9.1f%%  %12ld\n", t, right.empty() ? 0.0 : 100.0 * static_cast<double>(kept) / static_cast<double>(right.size()),
                static_cast<long>(passed));
  }
  return 0;
}
