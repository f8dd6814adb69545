// Chessboard inner corners (OpenCV's detector with sub-pixel refinement), row by row from the
// first corner OpenCV reports, as calibrateCamera numbers them.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

namespace artrack::detect {

// `cols` x `rows` inner corners. Empty if the board is not found whole.
std::optional<std::vector<cv::Point2d>> detect_chessboard(const cv::Mat& gray, int cols, int rows);

// Unlabeled corner points (Shi-Tomasi, refined to sub-pixel), for corner_object targets.
std::vector<cv::Point2d> detect_corners(const cv::Mat& gray, int max_corners = 400);
// The same within a region of the frame (coordinates stay the frame's): the quality threshold is
// relative to the strongest corner of the region.
std::vector<cv::Point2d> detect_corners(const cv::Mat& gray, cv::Rect region, int max_corners = 400);

}  // namespace artrack::detect
