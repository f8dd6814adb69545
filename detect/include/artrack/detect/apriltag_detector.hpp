// AprilTag 3 detection through libapriltag, wrapping OpenCV image memory without copies.
//
// Corners are returned in OpenCV's pixel convention (pixel centres at integer coordinates) and
// in libapriltag's order p[0..3], which docs/DESIGN.md maps to the tag-frame points
// (-s/2,-s/2,0), (s/2,-s/2,0), (s/2,s/2,0), (-s/2,s/2,0) (x right, y to the tag's top, z out of
// the printed face). libapriltag 3.3 (Debian) puts pixel centres at (0.5, 0.5); that offset is
// removed, and the corners are re-fitted on the full-resolution image (refine_corners).
#pragma once

#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace artrack::detect {

// Every libapriltag option, with its trade-off (apriltag.h).
struct AprilTagOptions {
  // tag36h11 tag36h10 tag25h9 tag16h5 tagStandard41h12 tagStandard52h13 tagCircle21h7
  // tagCircle49h12 tagCustom48h12 (every family libapriltag 3.3 ships)
  std::string family = "tag36h11";
  // Quad detection on an image decimated by this factor: 2 is ~4x faster with a small loss of
  // detection range; decoding still uses the full image. 1 to 16.
  float quad_decimate = 2.0f;
  // Gaussian blur sigma before segmentation; ~0.8 helps very noisy images. At most 10.
  float quad_sigma = 0.0f;
  // Threads of libapriltag's own worker pool.
  int nthreads = 1;
  // Snap quad edges to strong gradients (cheap; matters when decimating).
  bool refine_edges = true;
  // Sharpening of the decoded payload; helps small tags.
  double decode_sharpening = 0.25;
  // Largest number of corrected bits accepted (more means more false positives); <= 2.
  int max_hamming = 1;
  // Re-fit the four edges of each tag on the full-resolution image (the mid-level crossing of
  // the black-white step along each edge's normal, then lines intersected): removes the
  // corner bias of libapriltag 3.3 (about half a pixel on the bottom and right edges of blurred
  // tags, at decimate 1 and 2 alike, and a fraction of a pixel up and left from its
  // refine_edges on sharp ones: tests/detect). Families whose quad has white inside (tagStandard*,
  // tagCircle*, tagCustom48h12) are re-fitted with the step the other way.
  bool refine_corners = true;

  bool is_valid(std::string* why = nullptr) const;
};

struct TagDetection {
  std::string family;
  int id = -1;
  int hamming = 0;
  float decision_margin = 0;
  std::array<cv::Point2d, 4> corners;  // pixels, OpenCV convention, libapriltag's order
  cv::Point2d centre;
};

// The printed pattern of a tag: total_width x total_width cells (8-bit, 0 black, 255 white),
// the black square spanning the central width_at_border cells. Nullopt for an unknown family
// or id.
struct TagImage {
  cv::Mat cells;
  int width_at_border = 0;
  int total_width = 0;
};
std::optional<TagImage> tag_image(const std::string& family, int id);

// The number of codes (valid ids are 0 .. codes - 1) and payload bits of a family; nullopt for
// an unknown family.
struct FamilyInfo {
  int codes = 0;
  int bits = 0;
};
std::optional<FamilyInfo> family_info(const std::string& family);

// libapriltag's decode table holds codes x (1 + bits + bits (bits - 1) / 2) entries at
// max_hamming 2 (tagStandard52h13: 64 million, gigabytes and tens of seconds to build); options
// whose table would exceed this many entries are refused.
inline constexpr long kMaxDecodeTableEntries = 4'000'000;

class AprilTagDetector {
 public:
  // Null and a reason if the options are invalid (unknown family, ...).
  static std::unique_ptr<AprilTagDetector> create(const AprilTagOptions& options,
                                                  std::string* error);
  ~AprilTagDetector();
  AprilTagDetector(const AprilTagDetector&) = delete;
  AprilTagDetector& operator=(const AprilTagDetector&) = delete;

  // `gray` is 8-bit single-channel; it is read in place (no copy).
  std::vector<TagDetection> detect(const cv::Mat& gray) const;
  // Only inside `regions` (clipped to the image; they should not overlap, or a tag inside two
  // is reported twice), corners in the whole image's pixels. A region's origin on a multiple
  // of quad_decimate samples the same pixels as the whole-frame scan does.
  // decimate: one quad decimation per region (empty: the options' own).
  std::vector<TagDetection> detect(const cv::Mat& gray, const std::vector<cv::Rect>& regions,
                                   const std::vector<float>& decimate = {}) const;
  const AprilTagOptions& options() const { return options_; }

 private:
  AprilTagDetector() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  AprilTagOptions options_;
};

}  // namespace artrack::detect
