// Bright or dark spots (DeMenthon's light sources, paper 002 sec. 17) as unlabeled points:
// thresholding, connected components, and an intensity-weighted centroid per spot (sub-pixel;
// pixel centres at integer coordinates).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace artrack::detect {

struct BlobOptions {
  bool bright = true;      // bright spots on a dark background (false: dark on bright)
  int threshold = -1;      // grey level; -1: Otsu's threshold
  double min_area = 3;     // pixels
  double max_area = 5000;  // pixels
};

std::vector<cv::Point2d> detect_blobs(const cv::Mat& gray, const BlobOptions& options = {});

}  // namespace artrack::detect
