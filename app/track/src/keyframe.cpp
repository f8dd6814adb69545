#include "artrack/track/keyframe.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "artrack/core/oi.hpp"

namespace artrack::track {

namespace {

// ORB: keypoints in the keyframe's object region and in the whole current frame. The frame's
// count is large (at 640x480 FAST finds fewer, about 2,600 on a photo background: all are kept)
// because the object is a small part of a cluttered frame and ORB keeps the strongest corners
// frame-wide: fewer would leave the print's to the background. The whole frame's ORB costs
// about 6 ms at 640x480.
constexpr int kKeyframeFeatures = 300;
constexpr int kFrameFeatures = 5000;
// A keypoint's descriptor patch (ORB's 31 px) must lie on the object: kFaceMarginPx inside the
// seen faces' outline.
constexpr int kFaceMarginPx = 6;
// Lowe's ratio: the best match's distance under this share of the second best's.
constexpr float kRatio = 0.8f;
// RANSAC: a match is an inlier within kRelocInlierPx of its projection; hypotheses from 4
// matches, at most kRansacIterations, stopping once a hypothesis has so many inliers that a
// better one is unlikely (the standard bound, 99 % confidence).
constexpr double kRelocInlierPx = 3.0;
constexpr int kRansacIterations = 300;
constexpr double kConfidence = 0.99;
// Accepted: enough inliers, a share of the matches, spread (the smaller principal deviation of
// their image positions; a cluster fixes the pose badly about one axis).
constexpr int kMinRelocInliers = 12;
constexpr double kMinRelocInlierShare = 0.3;
constexpr double kMinRelocSpreadPx = 8;
constexpr double kNearZ = 1e-6;

double residual_px(const Vec3& model, const cv::Point2f& at, const Pose& pose, const Camera& camera) {
  return texture_residual_px(TexturePoint{model, at, -1}, pose, camera);
}

// The keyframe's keypoints on its seen faces, each placed on its face at the keyframe's pose.
void describe(Keyframe& k, const TextureFaces& model, const Camera& camera) {
  k.described = true;
  const std::vector<std::vector<cv::Point>> polygons = seen_face_polygons(k.pose, k.seen, model, camera);
  if (polygons.empty()) return;
  const cv::Mat mask = face_mask(k.frame.size(), polygons, cv::Point(0, 0), kFaceMarginPx);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  cv::ORB::create(kKeyframeFeatures)->detectAndCompute(k.frame, mask, keypoints, descriptors);
  for (size_t i = 0; i < keypoints.size(); ++i) {
    TexturePoint p{Vec3::Zero(), keypoints[i].pt, -1};
    if (!place_on_face(p, k.pose, k.seen, model, camera)) continue;
    k.model.push_back(p.model);
    k.descriptors.push_back(descriptors.row(static_cast<int>(i)));
  }
}

}  // namespace

void store_keyframe(Keyframe& keyframe, const cv::Mat& gray, const Pose& pose,
                    const std::vector<bool>& seen) {
  keyframe.clear();
  keyframe.frame = gray;
  keyframe.pose = pose;
  keyframe.seen = seen;
}

Relocalization relocalize(Keyframe& keyframe, const cv::Mat& gray, const TextureFaces& model,
                          const Camera& camera) {
  Relocalization r;
  if (!keyframe.valid() || gray.empty()) return r;
  if (!keyframe.described) describe(keyframe, model, camera);
  r.keypoints = static_cast<int>(keyframe.model.size());
  if (r.keypoints < kMinRelocInliers) return r;
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  cv::ORB::create(kFrameFeatures)->detectAndCompute(gray, cv::noArray(), keypoints, descriptors);
  if (keypoints.size() < 2) return r;
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_HAMMING).knnMatch(keyframe.descriptors, descriptors, knn, 2);
  std::vector<Vec3> object;
  std::vector<Vec2> normalized;
  std::vector<cv::Point2f> image;
  for (const auto& m : knn) {
    if (m.size() < 2 || !(m[0].distance < kRatio * m[1].distance)) continue;
    object.push_back(keyframe.model[static_cast<size_t>(m[0].queryIdx)]);
    const cv::Point2f at = keypoints[static_cast<size_t>(m[0].trainIdx)].pt;
    image.push_back(at);
    normalized.push_back(camera.normalized_from_pixel(Vec2(at.x, at.y)));
  }
  r.matches = static_cast<int>(object.size());
  if (r.matches < kMinRelocInliers) return r;

  auto inliers_of = [&](const Pose& pose) {
    std::vector<int> in;
    for (size_t i = 0; i < object.size(); ++i)
      if (residual_px(object[i], image[i], pose, camera) <= kRelocInlierPx) in.push_back(static_cast<int>(i));
    return in;
  };
  // Seeded per call: the same frames give the same pose.
  std::mt19937 rng(0x5eed);
  std::uniform_int_distribution<size_t> pick(0, object.size() - 1);
  OiOptions quick;
  quick.max_iterations = 30;
  std::vector<int> best;
  Pose best_pose;
  int needed = kRansacIterations;
  for (int it = 0; it < needed && it < kRansacIterations; ++it) {
    std::array<size_t, 4> s{};
    for (size_t j = 0; j < s.size(); ++j) {
      bool repeat = true;
      while (repeat) {
        s[j] = pick(rng);
        repeat = std::find(s.begin(), s.begin() + static_cast<long>(j), s[j]) != s.begin() + static_cast<long>(j);
      }
    }
    std::array<Vec3, 4> so;
    std::array<Vec2, 4> sn;
    for (size_t j = 0; j < s.size(); ++j) so[j] = object[s[j]], sn[j] = normalized[s[j]];
    // Two starts: OI's own weak-perspective one (sec. 3.4) and the keyframe's rotation (a
    // print's four points are often coplanar, where the weak-perspective start can take the
    // mirrored reading).
    const Mat3& R = keyframe.pose.rotation;
    const Pose from_keyframe{R, oi_translation(so, sn, R)};
    for (const PoseResult& h : {oi(so, sn, quick), oi_refine(so, sn, from_keyframe, quick)}) {
      if (!h.cam_from_object.is_finite()) continue;
      std::vector<int> in = inliers_of(h.cam_from_object);
      if (in.size() > best.size()) {
        best = std::move(in);
        best_pose = h.cam_from_object;
        const double w = static_cast<double>(best.size()) / static_cast<double>(object.size());
        const double p4 = std::pow(w, 4.0);
        if (p4 >= 1.0) {
          needed = 0;
        } else if (p4 > 0) {
          needed = static_cast<int>(std::ceil(std::log(1 - kConfidence) / std::log(1 - p4)));
        }
      }
    }
  }
  if (static_cast<int>(best.size()) < kMinRelocInliers) return r;
  // Refined on its inliers, twice (the inliers of the refined pose, then again).
  Pose pose = best_pose;
  for (int round = 0; round < 2; ++round) {
    std::vector<Vec3> o;
    std::vector<Vec2> n;
    for (int i : best) o.push_back(object[static_cast<size_t>(i)]), n.push_back(normalized[static_cast<size_t>(i)]);
    const PoseResult refined = oi_refine(o, n, pose);
    if (!refined.cam_from_object.is_finite()) break;
    std::vector<int> in = inliers_of(refined.cam_from_object);
    if (in.size() < best.size()) break;
    pose = refined.cam_from_object;
    best = std::move(in);
  }
  r.pose = pose;
  r.inliers = static_cast<int>(best.size());
  std::vector<cv::Point2f> at;
  double ss = 0;
  for (int i : best) {
    at.push_back(image[static_cast<size_t>(i)]);
    ss += std::pow(residual_px(object[static_cast<size_t>(i)], image[static_cast<size_t>(i)], pose, camera), 2);
  }
  r.rms_px = std::sqrt(ss / static_cast<double>(best.size()));
  r.ok = r.inliers >= kMinRelocInliers &&
         r.inliers >= kMinRelocInlierShare * static_cast<double>(r.matches) &&
         smaller_spread_px(at) >= kMinRelocSpreadPx;
  return r;
}

}  // namespace artrack::track
