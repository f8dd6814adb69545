// A score of a pose against the image alone, the same for every tracker (ours and peers): the
// object's silhouette (convex hull of its projected points) sampled every pixel, and the mean
// distance of those samples to the nearest Canny edge of the frame, capped at 10 px. No tracker
// computes it, so it can tell which of two disagreeing poses the image supports.
#pragma once

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"

namespace artrack::testing {

// Distance to the nearest Canny edge (CV_32F), computed once per frame.
inline cv::Mat edge_distance(const cv::Mat& gray) {
  cv::Mat blurred, edges, distance;
  cv::GaussianBlur(gray, blurred, cv::Size(5, 5), 1.0);
  cv::Canny(blurred, edges, 20, 60);
  cv::distanceTransform(255 - edges, distance, cv::DIST_L2, 5);
  return distance;
}

inline double silhouette_px(const Camera& camera, const Pose& pose,
                            const std::vector<Vec3>& points, const cv::Mat& distance) {
  constexpr float kCapPx = 10;
  std::vector<cv::Point2f> pts;
  for (const Vec3& c : points) {
    const Vec3 q = pose * c;
    if (!(q.z() > 0)) return kCapPx;
    const Vec2 p = camera.project(q);
    pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  std::vector<cv::Point2f> hull;
  cv::convexHull(pts, hull);
  double sum = 0;
  int count = 0;
  for (size_t i = 0; i < hull.size(); ++i) {
    const cv::Point2f a = hull[i], b = hull[(i + 1) % hull.size()];
    const int n = std::max(2, static_cast<int>(cv::norm(b - a)));
    for (int k = 0; k < n; ++k) {
      const cv::Point2f p = a + (b - a) * (static_cast<float>(k) / static_cast<float>(n));
      if (p.x < 0 || p.y < 0 || p.x >= static_cast<float>(distance.cols) ||
          p.y >= static_cast<float>(distance.rows))
        continue;
      sum += std::min(kCapPx, distance.at<float>(static_cast<int>(p.y), static_cast<int>(p.x)));
      ++count;
    }
  }
  return count > 0 ? sum / count : kCapPx;
}

}  // namespace artrack::testing
