// core/pose_covariance.hpp: the predicted covariance is the spread of the poses our solver
// actually returns under that noise (Monte Carlo), for 3D points and for a tag's four corners.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "artrack/core/oi.hpp"
#include "artrack/core/pose_covariance.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/synthetic.hpp"

namespace artrack {
namespace {

using synthetic::Rng;

// The solver's pose errors, in the covariance's coordinates, over `trials` noisy images.
struct Spread {
  Mat6 empirical = Mat6::Zero();
  double mean_mahalanobis2 = 0;
};
Spread monte_carlo(const Pose& truth, const std::vector<Vec3>& object, double sigma, int trials,
                   Rng& rng, const Mat6& predicted) {
  std::normal_distribution<double> noise(0, sigma);
  Spread s;
  const Eigen::LDLT<Mat6> inverse(predicted);
  for (int k = 0; k < trials; ++k) {
    std::vector<Vec2> image;
    for (const auto& x : object) {
      const Vec3 p = truth * x;
      image.emplace_back(p.x() / p.z() + noise(rng), p.y() / p.z() + noise(rng));
    }
    SolveOptions options;
    options.posit.warm_start = &truth;
    const PoseResult r = solve(Method::automatic, object, image, options);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = rodrigues_from_rotation(r.cam_from_object.rotation * truth.rotation.transpose());
    e.tail<3>() = r.cam_from_object.translation - truth.translation;
    s.empirical += e * e.transpose() / trials;
    s.mean_mahalanobis2 += e.dot(inverse.solve(e)) / trials;
  }
  return s;
}

// Each standard deviation within kSpreadRatio of the prediction, and the mean squared
// Mahalanobis distance of the errors near its expectation, 6 (kMahalanobisTolerance).
constexpr double kSpreadRatio = 0.2;
constexpr double kMahalanobisTolerance = 0.8;

TEST(PoseCovariance, PredictsTheSpreadOfSolvedPoses) {
  Rng rng(21);
  for (int problem = 0; problem < 4; ++problem) {
    const auto p = synthetic::object_scene(rng, 8, 5, 0);
    const double sigma = 0.5 / 760;  // half a pixel at f = 760
    const auto predicted = pose_covariance(p.cam_from_object, p.object, sigma);
    ASSERT_TRUE(predicted);
    const Spread s = monte_carlo(p.cam_from_object, p.object, sigma, 1500, rng, *predicted);
    for (int i = 0; i < 6; ++i)
      EXPECT_NEAR(std::sqrt(s.empirical(i, i) / (*predicted)(i, i)), 1.0, kSpreadRatio)
          << "problem " << problem << " axis " << i;
    EXPECT_NEAR(s.mean_mahalanobis2, 6.0, kMahalanobisTolerance) << "problem " << problem;
  }
}

TEST(PoseCovariance, ATagsFourCornersToo) {
  Rng rng(3);
  const auto corners = synthetic::tag_corners(0.05);
  for (const Vec3& eye : {Vec3(0.05, -0.1, 0.4), Vec3(-0.2, -0.25, 0.3)}) {
    const Pose truth = synthetic::look_at(eye, Vec3::Zero());
    const double sigma = 0.2 / 700;
    const auto predicted = pose_covariance(truth, corners, sigma);
    ASSERT_TRUE(predicted);
    const Spread s = monte_carlo(truth, corners, sigma, 1500, rng, *predicted);
    for (int i = 0; i < 6; ++i)
      EXPECT_NEAR(std::sqrt(s.empirical(i, i) / (*predicted)(i, i)), 1.0, kSpreadRatio)
          << "axis " << i;
    EXPECT_NEAR(s.mean_mahalanobis2, 6.0, kMahalanobisTolerance);
  }
}

// Issue 24 item 6's specification: over 500 seeded noise trials of a tag at several distances
// and viewing angles, the standard deviation solve() predicts for each of the 6 parameters
// (its PoseResult::covariance, at the noise each trial's own residual shows over 2N - 6
// degrees of freedom) within 20 % of the spread of the poses it returns. The prediction is
// the RMS over the trials of the predicted deviation (sqrt of the mean predicted variance):
// one trial's is scaled by its residual's chi-square with 2 degrees of freedom. Of the planar
// ambiguity's two minima the one a tracker would keep is measured (tracked(), below); a
// trial that still lands in the other minimum (a flip: its rotation error beyond any noise,
// a squared Mahalanobis distance over kFlipMahalanobis2 at the true noise) is counted, at most
// kMaxFlipShare of them, and left out: the covariance describes the spread about a minimum,
// not a jump to the other. Nearer head-on or farther the flips grow (FINDINGS.md).
constexpr int kTrials = 500;
constexpr double kTagEdge = 0.08;   // metres
constexpr double kNoisePx = 0.3;    // per coordinate
constexpr double kItemRatio = 0.2;  // the item's "within 20 %"
constexpr double kFlipMahalanobis2 = 50;  // chi-square, 3 dof: p ~ 1e-10
constexpr double kMaxFlipShare = 0.02;

// A tag seen from `distance` with its normal `view_deg` from the line of sight, at azimuth
// `azimuth_deg`, and off the image centre by turning the camera `off_deg` about its y axis.
Pose tag_view(double distance, double view_deg, double azimuth_deg, double off_deg) {
  const double v = view_deg * M_PI / 180, a = azimuth_deg * M_PI / 180;
  const Vec3 eye = distance * Vec3(std::sin(v) * std::cos(a), std::sin(v) * std::sin(a),
                                   std::cos(v));
  const Mat3 turn = Eigen::AngleAxisd(off_deg * M_PI / 180, Vec3::UnitY()).toRotationMatrix();
  return Pose(turn, Vec3::Zero()) * synthetic::look_at(eye, Vec3::Zero());
}

Eigen::Matrix<double, 6, 1> pose_error(const Pose& estimate, const Pose& truth) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = rodrigues_from_rotation(estimate.rotation * truth.rotation.transpose());
  e.tail<3>() = estimate.translation - truth.translation;
  return e;
}

// The result a tracker keeps when the previous frame's pose is the truth (pose_stage.cpp): the
// alternative when it explains the image about as well (kAmbiguityResidualRatio, 1.5) and is
// nearer in rotation.
const PoseResult* tracked(const PoseResult& r, const Pose& truth) {
  const PoseResult* alt = r.alternative();
  if (!r.ok()) return nullptr;
  if (alt && alt->ok() && alt->residual_rms < 1.5 * r.residual_rms &&
      pose_error(alt->cam_from_object, truth).head<3>().norm() <
          pose_error(r.cam_from_object, truth).head<3>().norm())
    return alt;
  return &r;
}

struct Ratios {
  Eigen::Matrix<double, 6, 1> empirical = Eigen::Matrix<double, 6, 1>::Zero();  // std
  Eigen::Matrix<double, 6, 1> predicted = Eigen::Matrix<double, 6, 1>::Zero();  // RMS std
  // The same noise taken as isotropic in normalized coordinates (pixels over sqrt(fx fy)),
  // ignoring the camera's aspect and distortion: what the check would say of that.
  Eigen::Matrix<double, 6, 1> naive = Eigen::Matrix<double, 6, 1>::Zero();
  int posed = 0, flips = 0;
  static double worst_of(const Eigen::Matrix<double, 6, 1>& p,
                         const Eigen::Matrix<double, 6, 1>& e) {
    double w = 0;
    for (int i = 0; i < 6; ++i) w = std::max(w, std::abs(p(i) / e(i) - 1));
    return w;
  }
  double worst() const { return worst_of(predicted, empirical); }
};

// kTrials noisy views of `truth` through `camera` (pixel noise kNoisePx), solved by solve().
Ratios trials(const Camera& camera, const Pose& truth, const CovarianceOptions& covariance,
              Rng& rng) {
  const auto corners = synthetic::tag_corners(kTagEdge);
  std::normal_distribution<double> noise(0, kNoisePx);
  Ratios r;
  SolveOptions options;
  options.covariance = covariance;
  const auto at_truth = pose_covariance_px(camera, truth, corners, kNoisePx);
  EXPECT_TRUE(at_truth);
  const Eigen::LDLT<Mat3> rotation_information(at_truth->topLeftCorner<3, 3>());
  for (int k = 0; k < kTrials; ++k) {
    std::vector<Vec2> image;
    for (const Vec3& x : corners) {
      const Vec2 px = camera.project(truth * x) + Vec2(noise(rng), noise(rng));
      image.push_back(camera.normalized_from_pixel(px));
    }
    const PoseResult solved = solve(Method::automatic, corners, image, options);
    const PoseResult* p = tracked(solved, truth);
    if (!p || !p->covariance.allFinite()) continue;
    const auto e = pose_error(p->cam_from_object, truth);
    const Vec3 e_rotation = e.head<3>();
    if (e_rotation.dot(rotation_information.solve(e_rotation)) > kFlipMahalanobis2) {
      ++r.flips;
      continue;
    }
    ++r.posed;
    r.empirical += e.cwiseProduct(e);
    r.predicted += p->covariance.diagonal();
    r.naive += pose_covariance(p->cam_from_object, corners,
                               camera.normalized_length(p->covariance_noise))
                   ->diagonal();
  }
  r.empirical = (r.empirical / r.posed).cwiseSqrt();
  r.predicted = (r.predicted / r.posed).cwiseSqrt();
  r.naive = (r.naive / r.posed).cwiseSqrt();
  return r;
}

Camera plain_camera() {
  Camera c;
  c.fx = c.fy = 800;
  c.cx = 320, c.cy = 240;
  return c;
}

// Distances 0.3 to 1.0 m (the tag 210 to 64 px across) and viewing angles 15 to 60 degrees;
// `check` runs each setup and returns its ratios.
// Returns the worst |ratio - 1| of the naive (normalized-noise) prediction.
template <typename Check>
double over_setups(const char* name, Check check) {
  double worst = 0, naive_worst = 0;
  int setup = 0;
  for (double distance : {0.3, 0.6, 1.0})
    for (double view : {15.0, 35.0, 60.0}) {
      const Pose truth = tag_view(distance, view, 40.0 * setup, setup % 2 ? 8 : -5);
      const Ratios r = check(truth, setup++);
      EXPECT_GE(r.posed, kTrials * 9 / 10) << name << " " << distance << " m " << view << " deg";
      EXPECT_LE(r.flips, kMaxFlipShare * kTrials) << name << " " << distance << " m " << view;
      std::printf("%s %.1f m %2.0f deg, %d flips: predicted / empirical std (wx wy wz tx ty tz)",
                  name, distance, view, r.flips);
      for (int i = 0; i < 6; ++i) {
        const double ratio = r.predicted(i) / r.empirical(i);
        std::printf(" %.3f", ratio);
        EXPECT_NEAR(ratio, 1.0, kItemRatio) << name << " " << distance << " m " << view
                                            << " deg, axis " << i;
      }
      std::printf("\n");
      worst = std::max(worst, r.worst());
      naive_worst = std::max(naive_worst, Ratios::worst_of(r.naive, r.empirical));
    }
  std::printf("%s: worst |ratio - 1| %.3f (noise isotropic in normalized units instead: %.3f)\n",
              name, worst, naive_worst);
  return naive_worst;
}

TEST(PoseCovariance, ASingleTagsSpreadFromEachFramesResidual) {
  const Camera camera = plain_camera();
  CovarianceOptions from_residual;
  from_residual.camera = &camera;
  over_setups("residual", [&](const Pose& truth, int setup) {
    Rng rng(100 + setup);
    return trials(camera, truth, from_residual, rng);
  });
}

// The same at a stated noise, through a camera whose pixels are not square and whose lens
// distorts (the Jacobian goes through both): the covariance is then in pixels' terms.
TEST(PoseCovariance, AStatedPixelNoiseThroughADistortingCamera) {
  Camera camera = plain_camera();
  camera.fx = 1000, camera.fy = 600;  // pixels 1.67 times as tall as wide
  camera.dist = {-0.28, 0.09, 0.001, -0.0008, 0};
  CovarianceOptions stated;
  stated.camera = &camera;
  stated.noise = kNoisePx;
  const double naive = over_setups("stated", [&](const Pose& truth, int setup) {
    Rng rng(200 + setup);
    return trials(camera, truth, stated, rng);
  });
  EXPECT_GT(naive, kItemRatio) << "the check tells the camera's pixels from normalized noise";
}

TEST(PoseCovariance, PixelJacobianIsTheCamerasDerivative) {
  Camera camera = plain_camera();
  camera.fx = 840, camera.fy = 760;
  camera.dist = {-0.28, 0.09, 0.001, -0.0008, 0.02};
  for (const Vec2& x : {Vec2(0, 0), Vec2(0.3, -0.2), Vec2(-0.45, 0.35)}) {
    const Eigen::Matrix2d j = camera.pixel_jacobian(x);
    for (int k = 0; k < 2; ++k) {
      const Vec2 h = 1e-6 * Vec2::Unit(k);
      const Vec2 numeric =
          (camera.pixel_from_normalized(x + h) - camera.pixel_from_normalized(x - h)) / 2e-6;
      EXPECT_LT((j.col(k) - numeric).norm(), 1e-5 * numeric.norm()) << x.transpose();
    }
  }
}

// An exact fit (noise-free corners) leaves the residual estimate at 0: no covariance unless
// a noise is stated; and solve() gives the alternative one too.
TEST(PoseCovariance, ExactFitNeedsAStatedNoise) {
  const Camera camera = plain_camera();
  const auto corners = synthetic::tag_corners(kTagEdge);
  const Pose truth = tag_view(0.5, 30, 20, 0);
  std::vector<Vec2> image;
  for (const Vec3& x : corners) image.push_back((truth * x).head<2>() / (truth * x).z());
  SolveOptions options;
  options.covariance.camera = &camera;
  const PoseResult exact = solve(Method::automatic, corners, image, options);
  ASSERT_TRUE(exact.ok());
  EXPECT_FALSE(exact.covariance.allFinite());
  options.covariance.noise = 0.3;
  const PoseResult stated = solve(Method::automatic, corners, image, options);
  ASSERT_TRUE(stated.ok());
  EXPECT_TRUE(stated.covariance.allFinite());
  EXPECT_EQ(stated.covariance_noise, 0.3);
  ASSERT_TRUE(stated.alternative());
  EXPECT_TRUE(stated.alternative()->covariance.allFinite());
  // Stated noise scales it by the square; the same in normalized units at 0.3 / f.
  const auto normalized = pose_covariance(stated.cam_from_object, corners, 0.3 / 800);
  ASSERT_TRUE(normalized);
  EXPECT_LT((stated.covariance - *normalized).norm(), 1e-9 * normalized->norm());
}

TEST(PoseCovariance, RefusesWhatDoesNotDetermineAPose) {
  const Pose pose(Mat3::Identity(), Vec3(0, 0, 1));
  EXPECT_FALSE(pose_covariance(pose, {Vec3(0, 0, 0), Vec3(1, 0, 0)}, 1e-3));
  EXPECT_FALSE(pose_covariance(pose, {Vec3(0, 0, 0), Vec3(0.1, 0, 0), Vec3(0.2, 0, 0),
                                      Vec3(0.3, 0, 0)}, 1e-3))
      << "collinear";
  EXPECT_FALSE(pose_covariance(pose, synthetic::tag_corners(0.05), 0));
  EXPECT_TRUE(pose_covariance(pose, synthetic::tag_corners(0.05), 1e-3));
}


// Edge poses (edge_pose_covariance): a box's visible edges projected at a known pose, points
// sampled along each with Gaussian image noise, each edge's line fitted to its points and the
// pose refined as the corner_object tracker refines it (ObjectTracker::refine_on_edges: OI with
// the fitted lines' plane projectors, one model point per edge point). Over 500 noise seeds per
// pose each predicted standard deviation (at the estimate, sigma from its residual, averaged over
// the seeds) is within 20 % of the empirical one.
struct BoxEdges {
  std::vector<Segment3> segments;  // the edges of the faces turned towards the camera
};
BoxEdges visible_box_edges(const Pose& pose, const Vec3& half) {
  std::vector<Vec3> corner;
  for (int i = 0; i < 8; ++i)
    corner.emplace_back((i & 1 ? 1 : -1) * half.x(), (i & 2 ? 1 : -1) * half.y(),
                        (i & 4 ? 1 : -1) * half.z());
  // The six faces: axis a, side s; corners with that coordinate's sign, in cyclic order.
  std::vector<std::pair<int, int>> edges;
  for (int a = 0; a < 3; ++a)
    for (int side = 0; side < 2; ++side) {
      Vec3 normal = Vec3::Zero();
      normal[a] = side ? 1 : -1;
      const Vec3 centre = normal.cwiseProduct(half);
      const Vec3 eye = -pose.rotation.transpose() * pose.translation;  // camera in the object
      if (!(normal.dot(eye - centre) > 0)) continue;
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      const int bit_a = 1 << a, bit_b = 1 << b, bit_c = 1 << c;
      const int base = side ? bit_a : 0;
      const int cyc[4] = {base, base | bit_b, base | bit_b | bit_c, base | bit_c};
      for (int k = 0; k < 4; ++k)
        edges.emplace_back(std::min(cyc[k], cyc[(k + 1) % 4]), std::max(cyc[k], cyc[(k + 1) % 4]));
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  BoxEdges out;
  for (const auto& [i, j] : edges) out.segments.push_back({corner[i], corner[j]});
  return out;
}

Vec2 project(const Vec3& p) { return p.head<2>() / p.z(); }

TEST(PoseCovariance, PredictsTheSpreadOfEdgePoses) {
  const double f = 800, sigma = 0.5 / f;  // half a pixel at f = 800
  const Vec3 half(0.10, 0.07, 0.05);
  const int per_edge = 25, trials = 500;
  std::vector<Pose> poses;
  {
    Pose p;
    p.rotation = rotation_from_rodrigues(Vec3(0.5, -0.6, 0.2));
    p.translation = Vec3(0.02, -0.01, 0.6);
    poses.push_back(p);
    p.rotation = rotation_from_rodrigues(Vec3(-0.9, 0.4, 0.8));
    p.translation = Vec3(-0.05, 0.03, 1.0);
    poses.push_back(p);
    p.rotation = rotation_from_rodrigues(Vec3(0.3, 1.0, -0.4));
    p.translation = Vec3(0.03, 0.02, 0.45);
    poses.push_back(p);
  }
  Rng rng(2026);
  std::normal_distribution<double> noise(0, sigma);
  const char* names[6] = {"w_x", "w_y", "w_z", "t_x", "t_y", "t_z"};
  for (size_t pi = 0; pi < poses.size(); ++pi) {
    const Pose& truth = poses[pi];
    const BoxEdges box = visible_box_edges(truth, half);
    ASSERT_GE(box.segments.size(), 6u);
    Mat6 empirical = Mat6::Zero();
    Eigen::Matrix<double, 6, 1> predicted_var = Eigen::Matrix<double, 6, 1>::Zero();
    int counted = 0;
    for (int trial = 0; trial < trials; ++trial) {
      std::vector<std::vector<Vec2>> points(box.segments.size());
      std::vector<Vec3> object;
      std::vector<Mat3> projectors;
      for (size_t k = 0; k < box.segments.size(); ++k) {
        const auto& [a, b] = box.segments[k];
        const Vec3 qa = truth * a, qb = truth * b;
        const Vec2 pa = project(qa), pb = project(qb);
        for (int i = 0; i < per_edge; ++i) {
          const double t = 0.05 + 0.9 * (i + 0.5) / per_edge;
          points[k].push_back(pa + t * (pb - pa) + Vec2(noise(rng), noise(rng)));
        }
        // The edge's line fitted to its points (total least squares), as the edge search fits
        // it, and its interpretation plane's projector.
        Vec2 mean = Vec2::Zero();
        for (const Vec2& x : points[k]) mean += x / per_edge;
        Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
        for (const Vec2& x : points[k]) scatter += (x - mean) * (x - mean).transpose();
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
        const Vec2 dir = eig.eigenvectors().col(1);
        const Vec3 nrm =
            Vec3(mean.x(), mean.y(), 1).cross(Vec3(mean.x() + dir.x(), mean.y() + dir.y(), 1))
                .normalized();
        const Mat3 projector = Mat3::Identity() - nrm * nrm.transpose();
        const Vec2 ab = pb - pa;
        for (const Vec2& x : points[k]) {
          const double u = std::clamp((x - pa).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
          const double s = u * qa.z() / ((1 - u) * qb.z() + u * qa.z());
          object.push_back(a + s * (b - a));
          projectors.push_back(projector);
        }
      }
      OiOptions options;
      const PoseResult r = oi_refine_projectors(object, projectors, truth, options);
      ASSERT_TRUE(r.cam_from_object.is_finite());
      const Pose& est = r.cam_from_object;
      Eigen::Matrix<double, 6, 1> e;
      e.head<3>() = rodrigues_from_rotation(est.rotation * truth.rotation.transpose());
      e.tail<3>() = est.translation - truth.translation;
      empirical += e * e.transpose() / trials;
      const double s_hat = edge_noise_from_residual(est, box.segments, points);
      const auto c = edge_pose_covariance(est, box.segments, points, s_hat);
      ASSERT_TRUE(c);
      predicted_var += c->diagonal();
      ++counted;
    }
    predicted_var /= counted;
    const auto at_truth = edge_pose_covariance(truth, box.segments,
                                               std::vector<std::vector<Vec2>>(), sigma);
    EXPECT_FALSE(at_truth);  // no points for the segments: undefined
    std::printf("edge pose %zu (%zu edges, z %.2f m):", pi, box.segments.size(),
                truth.translation.z());
    for (int i = 0; i < 6; ++i) {
      const double predicted = std::sqrt(predicted_var(i)), seen = std::sqrt(empirical(i, i));
      std::printf(" %s %.3g/%.3g", names[i], predicted, seen);
      EXPECT_NEAR(seen / predicted, 1.0, kSpreadRatio) << "pose " << pi << " " << names[i];
    }
    std::printf("  (predicted/empirical sigma; rad, m)\n");
  }
}

// The Jacobian is the derivative of the point-to-line distance: the covariance from it matches
// one from central differences.
TEST(PoseCovariance, EdgeJacobianMatchesFiniteDifferences) {
  Pose pose;
  pose.rotation = rotation_from_rodrigues(Vec3(0.4, -0.3, 0.2));
  pose.translation = Vec3(0.05, -0.02, 0.7);
  const BoxEdges box = visible_box_edges(pose, Vec3(0.1, 0.08, 0.06));
  std::vector<std::vector<Vec2>> points(box.segments.size());
  Rng rng(5);
  std::uniform_real_distribution<double> along(0, 1), off(-0.01, 0.01);
  for (size_t k = 0; k < box.segments.size(); ++k)
    for (int i = 0; i < 6; ++i) {
      const Vec2 pa = project(pose * box.segments[k].first), pb = project(pose * box.segments[k].second);
      points[k].push_back(pa + along(rng) * (pb - pa) + Vec2(off(rng), off(rng)));
    }
  auto distance = [&](const Pose& p, size_t k, const Vec2& x) {
    const Vec3 l = (p * box.segments[k].first).cross(p * box.segments[k].second);
    return l.dot(Vec3(x.x(), x.y(), 1)) / l.head<2>().norm();
  };
  Mat6 information = Mat6::Zero();
  const double h = 1e-6;
  for (size_t k = 0; k < box.segments.size(); ++k)
    for (const Vec2& x : points[k]) {
      Eigen::Matrix<double, 1, 6> j;
      for (int i = 0; i < 6; ++i) {
        Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
        d(i) = h;
        auto moved = [&](double sign) {
          Pose p = pose;
          p.rotation = rotation_from_rodrigues(sign * d.head<3>()) * pose.rotation;
          p.translation = pose.translation + sign * d.tail<3>();
          return p;
        };
        j(i) = (distance(moved(1), k, x) - distance(moved(-1), k, x)) / (2 * h);
      }
      information += j.transpose() * j;
    }
  const auto c = edge_pose_covariance(pose, box.segments, points, 1.0);
  ASSERT_TRUE(c);
  const Mat6 numeric = information.inverse();
  EXPECT_LT((*c - numeric).norm(), 1e-4 * numeric.norm());
  // One edge (a line) does not fix a pose.
  EXPECT_FALSE(edge_pose_covariance(pose, std::span(box.segments).first(1),
                                    std::vector(points.begin(), points.begin() + 1), 1.0));
  EXPECT_TRUE(std::isnan(edge_noise_from_residual(pose, std::span(box.segments).first(1),
                                                  {std::vector<Vec2>(6, Vec2::Zero())})));
}

}  // namespace
}  // namespace artrack
