// Bright or dark spots (DeMenthon's light sources, DeMenthon & Davis 1995 sec. 17) as unlabeled
// points.
//
// A dot is an extremal region (Matas et al. 2002): a connected set of pixels brighter than every
// pixel around it, at some grey level; all of them form the image's component tree. There is no
// global threshold: each dot is taken at its own level, the lowest at which it is still a compact
// ellipse of bounded size, before it meets a higher branch (the elder rule) or its surroundings.
// The branches are grown one at a time by floods from seeded maxima, brightest first, so the work
// is that of the dots and their surroundings. A dot next to a large bright area is a branch of
// its own until the two meet at the dark level between them; the large area fails the size test
// at every level.
//
// Tests per candidate: area (min/max), the moment ellipse's axis ratio (elongation; dots seen
// at 70 degrees of tilt have ratio ~0.34) and fill (area over the moment ellipse's area: ~1 for
// an ellipse, lower for rings, arcs, crosses), and contrast in units of the image noise: the
// branch's height above the level where it was taken (its dynamics, Grimaud 1992), then the
// mean of the 3 x 3 pixels at the centroid over a ring of background around the ellipse. The
// centroid is intensity-weighted above that ring's robustly fitted plane (sub-pixel; pixel
// centres at integer coordinates).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace artrack::detect {

struct BlobOptions {
  bool bright = true;  // bright spots on a dark background (false: dark on bright)
  // Area at the dot's own level (near its background), in pixels. 5: a spot narrower than ~2.5 px
  // at its base is under-sampled, and its centroid is pulled towards pixel centres (peak locking,
  // Westerweel 1997) whatever the weighting. 5000: a disc 80 px across (the near dot of ViSP's
  // mire-2 covers ~2600).
  double min_area = 5;
  double max_area = 5000;
  // Minor over major axis of the moment ellipse. A circle tilted by t has ratio cos t: 0.25 admits
  // ~75 degrees (blur rounds small dots, so thin ellipses measure rounder than they are).
  double min_axis_ratio = 0.25;
  // Area over the moment ellipse's area (pi * 4 * sqrt(det C)). A digitised ellipse measures
  // 0.95..1.05, a square 0.95, a ring ~0.6, two touching discs 0.89, an L or a cross < 0.8.
  double min_fill = 0.8;
  // Contrast, in units of the noise's standard deviation: the branch's dynamics, and the mean
  // over the 3 x 3 pixels at the centroid above the ring's background plane (noise: the image's,
  // or the ring's own spread where that is larger: texture). 5: Rose's (1948) criterion for
  // seeing a spot in noise; at 5 no pure-noise frame of the tests gives a blob.
  double min_contrast = 5;
  // The image noise's standard deviation in grey levels; <= 0: estimated from the frame (the
  // median absolute response of Immerkaer's 1996 Laplacian-difference mask, robust to edges and
  // texture), not under 1 (8-bit quantisation and a clean render still leave ~0.3..1).
  double noise_sigma = -1;

  // In range (the reason names the field, its range and the value: "min_area must be > 0 (got
  // 0)"); detect_blob_details finds nothing with options that are not.
  bool is_valid(std::string* why = nullptr) const;
};

// One detected spot.
struct Blob {
  cv::Point2d centre;     // intensity-weighted above the ring's background plane
  double area = 0;        // pixels, at the level the dot was taken
  double axis_ratio = 0;  // minor over major axis of the moment ellipse
  double fill = 0;        // area over the moment ellipse's area
  double major = 0;       // semi-axes of the moment ellipse (2 sqrt of the eigenvalues), pixels
  double minor = 0;
  double angle = 0;        // of the major axis from +x, radians
  double contrast = 0;     // mean of the 3 x 3 pixels at the centre above the background plane
  double background = 0;   // the background plane at the centre
  double noise = 0;        // the noise sigma the contrast was tested against (image or ring)
};

std::vector<Blob> detect_blob_details(const cv::Mat& gray, const BlobOptions& options = {});

// The centres of detect_blob_details.
std::vector<cv::Point2d> detect_blobs(const cv::Mat& gray, const BlobOptions& options = {});

// The noise estimate used when BlobOptions::noise_sigma <= 0 (grey levels, not floored).
double estimate_noise_sigma(const cv::Mat& gray);

}  // namespace artrack::detect
