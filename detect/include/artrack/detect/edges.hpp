// Image lines observed along projected model edges ("moving edges": Harris' RAPiD, and ViSP's
// vpMe that its model-based tracker is built on).
//
// A model edge projected with the predicted pose is sampled every `spacing_px`; at each sample
// the smoothed image is searched along the edge's normal, within +-range_px, for the strongest
// intensity step of one polarity (dark-to-bright or bright-to-dark across the edge, the one most
// samples agree on). The found points are fitted by a line robustly (RANSAC on pairs, then total
// least squares on the inliers): that line is the edge's observation, an image line for NLL
// (Ansar & Daniilidis 2003 sec. 2.3) and for OI with plane constraints.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace artrack::detect {

struct EdgeSearchOptions {
  double spacing_px = 4;     // between samples along the projected edge (ViSP's cube: 4)
  double range_px = 10;      // searched either side of the projected edge, along its normal
  double end_margin = 0.12;  // share of the edge left out at each end (corners, other edges)
  double min_step = 3;       // weakest accepted intensity gradient (grey levels per pixel)
  double inlier_px = 1.0;    // RANSAC distance of an inlier to the fitted line
  double min_inlier_share = 0.5;  // of the samples, for the edge to count as observed
  int min_inliers = 5;
  // Of the distinct lines the samples support (each with the inliers above; up to max_lines),
  // the one returned: the best supported (the default), or with `nearest` the one nearest the
  // projected edge. A start a few pixels off lies nearer its own edge than a background edge
  // that crosses it or runs beside it, which may be the better supported (multiple-hypothesis
  // moving edges: Vacchetti, Lepetit & Fua 2004, sec. 3; ViSP's vpMe keeps several too).
  int max_lines = 1;
  bool nearest = false;
  // The reason names the field, its range and the value ("range_px must be > 0 (got 0)").
  bool is_valid(std::string* why = nullptr) const;
};

struct EdgeObservation {
  bool found = false;
  cv::Point2d a, b;  // the fitted line, at the feet of the projected edge's two ends
  int samples = 0;   // along the edge, inside the image
  int inliers = 0;
  double rms_px = 0;  // of the inliers about the fitted line
  double strength = 0;  // mean gradient across the line at the inliers (grey levels per pixel)
  int polarity = 0;   // +1: brighter on the left of a -> b, -1: darker
  std::vector<cv::Point2d> points;  // the inliers (for drawing and tests)
};

// The frame smoothed once (Gaussian, sigma in pixels), then searched along any number of edges.
// With a region, only that part is smoothed (a tracked object covers a fraction of the frame);
// searches must then stay inside it (samples whose search line leaves it are skipped).
class EdgeImage {
 public:
  explicit EdgeImage(const cv::Mat& gray, double sigma = 1.0);
  EdgeImage(const cv::Mat& gray, cv::Rect region, double sigma = 1.0);
  // Searches along the projected edge a -> b (pixels). polarity 0: chosen from the image.
  EdgeObservation search(cv::Point2d a, cv::Point2d b, const EdgeSearchOptions& options,
                         int polarity = 0) const;
  // Steps parallel to an observed edge, from gap_px to gap_px + reach_px beside its line on
  // either side (either polarity): per sample, the strongest gradient maximum there; the
  // offsets (along the normal to the left of a -> b, pixels) that at least `share` of the
  // samples agree on to within a pixel, one per side at most. A cheap scan: the caller fits a
  // line at an offset found (search) only where there is one.
  std::vector<double> parallel_steps(const EdgeObservation& o, double gap_px, double reach_px,
                                     double share, const EdgeSearchOptions& options) const;
  cv::Size size() const { return image_.size(); }  // the frame's

 private:
  double at(double x, double y) const;  // bilinear
  cv::Mat image_;                       // CV_8U, smoothed (inside region_)
  cv::Rect region_;
};

}  // namespace artrack::detect
