#include "artrack/detect/blobs.hpp"

#include <algorithm>
#include <opencv2/imgproc.hpp>

namespace artrack::detect {

std::vector<cv::Point2d> detect_blobs(const cv::Mat& gray, const BlobOptions& options) {
  CV_Assert(gray.type() == CV_8UC1);
  cv::Mat mask;
  const int type = options.bright ? cv::THRESH_BINARY : cv::THRESH_BINARY_INV;
  if (options.threshold < 0)
    cv::threshold(gray, mask, 0, 255, type | cv::THRESH_OTSU);
  else
    cv::threshold(gray, mask, options.threshold, 255, type);
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  // The background level, for weights that vanish at the spot's edge.
  const double background = cv::mean(gray, ~mask)[0];
  std::vector<cv::Point2d> out;
  for (int c = 1; c < count; ++c) {
    const int area = stats.at<int>(c, cv::CC_STAT_AREA);
    if (area < options.min_area || area > options.max_area) continue;
    // Weighted centroid over the component grown by two pixels (the spot's soft rim counts).
    const cv::Rect box(
        stats.at<int>(c, cv::CC_STAT_LEFT) - 2, stats.at<int>(c, cv::CC_STAT_TOP) - 2,
        stats.at<int>(c, cv::CC_STAT_WIDTH) + 4, stats.at<int>(c, cv::CC_STAT_HEIGHT) + 4);
    const cv::Rect roi = box & cv::Rect(0, 0, gray.cols, gray.rows);
    // Weights above the background; those under a tenth of the spot's peak are dropped, or the
    // background noise around the spot would pull the centroid towards the box's centre.
    auto weight = [&](int x, int y) {
      const double value = gray.at<uint8_t>(y, x);
      return options.bright ? value - background : background - value;
    };
    double peak = 0;
    for (int y = roi.y; y < roi.y + roi.height; ++y)
      for (int x = roi.x; x < roi.x + roi.width; ++x)
        if (labels.at<int>(y, x) == c) peak = std::max(peak, weight(x, y));
    double sw = 0, sx = 0, sy = 0;
    for (int y = roi.y; y < roi.y + roi.height; ++y)
      for (int x = roi.x; x < roi.x + roi.width; ++x) {
        const int l = labels.at<int>(y, x);
        if (l != c && l != 0) continue;  // another spot's pixels
        const double w = weight(x, y) - 0.1 * peak;
        if (w <= 0) continue;
        sw += w;
        sx += w * x;
        sy += w * y;
      }
    if (sw > 0) out.emplace_back(sx / sw, sy / sw);
  }
  return out;
}

}  // namespace artrack::detect
