#include "artrack/detect/chessboard.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace artrack::detect {

std::optional<std::vector<cv::Point2d>> detect_chessboard(const cv::Mat& gray, int cols, int rows) {
  std::vector<cv::Point2f> corners;
  const bool found = cv::findChessboardCorners(
      gray, cv::Size(cols, rows), corners,
      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
  if (!found || static_cast<int>(corners.size()) != cols * rows) return std::nullopt;
  // The window of OpenCV's calibration sample (11 x 11).
  cv::cornerSubPix(gray, corners, cv::Size(11, 11), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
  std::vector<cv::Point2d> out(corners.begin(), corners.end());
  return out;
}

std::vector<cv::Point2d> detect_corners(const cv::Mat& gray, cv::Rect region, int max_corners) {
  region &= cv::Rect(0, 0, gray.cols, gray.rows);
  if (region.width < 8 || region.height < 8) return {};
  std::vector<cv::Point2d> corners = detect_corners(gray(region), max_corners);
  for (auto& c : corners) c += cv::Point2d(region.x, region.y);
  return corners;
}

std::vector<cv::Point2d> detect_corners(const cv::Mat& gray, int max_corners) {
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(gray, corners, max_corners, 0.005, 4);
  if (!corners.empty())
    cv::cornerSubPix(gray, corners, cv::Size(4, 4), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 20, 0.01));
  return {corners.begin(), corners.end()};
}

}  // namespace artrack::detect
