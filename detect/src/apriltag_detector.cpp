#include "artrack/detect/apriltag_detector.hpp"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>
}

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <opencv2/imgproc.hpp>

namespace artrack::detect {

namespace {

struct FamilyFunctions {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

constexpr FamilyFunctions kFamilies[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag36h10", tag36h10_create, tag36h10_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
    {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
    {"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
    {"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
    {"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
};

const FamilyFunctions* find_family(const std::string& name) {
  for (const auto& f : kFamilies)
    if (name == f.name) return &f;
  return nullptr;
}

// libapriltag 3.3 reports corners with pixel centres at (0.5, 0.5).
constexpr double kApriltagPixelCentre = 0.5;

double bilinear(const cv::Mat& gray, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= gray.cols || y0 + 1 >= gray.rows) return -1;
  const double fx = x - x0, fy = y - y0;
  const uint8_t* r0 = gray.ptr<uint8_t>(y0);
  const uint8_t* r1 = gray.ptr<uint8_t>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
         fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

// Re-fits each edge of the quad: along the edge's normal, the step from the black border to
// the white margin is located where the profile crosses the mid-level between its dark and
// bright ends (unbiased for a symmetric blur); a line through those points per edge, and the
// corners as intersections of adjacent lines. Keeps the old corners if any edge fails.
// reversed: the family's quad has white inside and black outside (tagStandard41h12,
// tagStandard52h13, tagCircle21h7, tagCircle49h12, tagCustom48h12): the step runs the other way.
void refine_tag_corners(const cv::Mat& gray, int width_at_border, bool reversed, TagDetection& t) {
  std::array<cv::Vec3d, 4> lines;  // a x + b y + c = 0, (a, b) unit outward normal
  const cv::Point2d centre = (t.corners[0] + t.corners[1] + t.corners[2] + t.corners[3]) / 4.0;
  for (int e = 0; e < 4; ++e) {
    const cv::Point2d a = t.corners[e], b = t.corners[(e + 1) % 4];
    const cv::Point2d d = b - a;
    const double length = std::hypot(d.x, d.y);
    if (length < 8) return;
    cv::Point2d n(d.y / length, -d.x / length);
    if (n.dot((a + b) * 0.5 - centre) < 0) n = -n;  // outward
    // Search half a cell inwards and outwards (the black border and the white margin are one
    // cell wide), at most 4 px.
    const double reach = std::min(4.0, 0.45 * length / width_at_border);
    std::vector<cv::Point2d> points;
    constexpr int kSamples = 12;
    for (int s = 0; s < kSamples; ++s) {
      const double u = 0.15 + 0.7 * s / (kSamples - 1);
      const cv::Point2d p = a + d * u;
      constexpr int kSteps = 17;
      double profile[kSteps];
      bool inside_image = true;
      for (int k = 0; k < kSteps; ++k) {
        const double off = -reach + 2 * reach * k / (kSteps - 1);
        profile[k] = bilinear(gray, p.x + n.x * off, p.y + n.y * off);
        if (profile[k] < 0) inside_image = false;
      }
      if (!inside_image) continue;
      // Inside end and outside end of the profile; the step must go the family's way.
      const double in = reversed ? std::max(profile[0], profile[1]) : std::min(profile[0], profile[1]);
      const double out = reversed ? std::min(profile[kSteps - 1], profile[kSteps - 2])
                                  : std::max(profile[kSteps - 1], profile[kSteps - 2]);
      if ((reversed ? in - out : out - in) < 20) continue;  // no clear step here
      const double mid = (in + out) / 2;
      for (int k = 0; k + 1 < kSteps; ++k) {
        const bool crosses = reversed ? profile[k] >= mid && profile[k + 1] < mid
                                      : profile[k] < mid && profile[k + 1] >= mid;
        if (crosses) {
          const double f = (mid - profile[k]) / (profile[k + 1] - profile[k]);
          const double off = -reach + 2 * reach * (k + f) / (kSteps - 1);
          points.push_back(p + n * off);
          break;
        }
      }
    }
    if (points.size() < 5) return;
    cv::Vec4d fit;
    cv::fitLine(points, fit, cv::DIST_L2, 0, 0.01, 0.01);
    const cv::Point2d dir(fit[0], fit[1]), on(fit[2], fit[3]);
    cv::Point2d normal(-dir.y, dir.x);
    lines[e] = cv::Vec3d(normal.x, normal.y, -(normal.x * on.x + normal.y * on.y));
  }
  std::array<cv::Point2d, 4> refined;
  for (int k = 0; k < 4; ++k) {
    // Corner k joins edge k-1 (corner k-1 to k) and edge k (corner k to k+1).
    const cv::Vec3d l1 = lines[(k + 3) % 4], l2 = lines[k];
    const cv::Vec3d x = l1.cross(l2);
    if (std::abs(x[2]) < 1e-12) return;
    refined[k] = {x[0] / x[2], x[1] / x[2]};
    if (std::hypot(refined[k].x - t.corners[k].x, refined[k].y - t.corners[k].y) > 3) return;
  }
  t.corners = refined;
}

}  // namespace

bool AprilTagOptions::is_valid(std::string* why) const {
  auto fail = [&](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (!find_family(family))
    return fail(
        "unknown tag family (tag36h11 tag25h9 tag16h5 tagStandard41h12 "
        "tagStandard52h13 tagCircle21h7 tagCircle49h12 tagCustom48h12)");
  // Bounds: beyond them libapriltag crashes (decimate 1e30: an image of size 0), allocates
  // absurdly (sigma 1e30: the kernel), or does nothing useful.
  if (!(quad_decimate >= 1.0f && quad_decimate <= 16.0f))
    return fail("quad_decimate must be in 1..16");
  if (!(quad_sigma >= 0.0f && quad_sigma <= 10.0f)) return fail("quad_sigma must be in 0..10");
  if (nthreads < 1 || nthreads > 64) return fail("nthreads must be in 1..64");
  if (!(decode_sharpening >= 0 && decode_sharpening <= 10))
    return fail("decode_sharpening must be in 0..10");
  if (max_hamming < 0 || max_hamming > 2) return fail("max_hamming must be 0, 1 or 2");
  const auto info = family_info(family);
  long per_code = 1;
  if (max_hamming >= 1) per_code += info->bits;
  if (max_hamming >= 2) per_code += static_cast<long>(info->bits) * (info->bits - 1) / 2;
  if (static_cast<long>(info->codes) * per_code > kMaxDecodeTableEntries)
    return fail("max_hamming too large for this family (its decode table would take gigabytes; "
                "use 1)");
  return true;
}

std::optional<FamilyInfo> family_info(const std::string& family) {
  const FamilyFunctions* functions = find_family(family);
  if (!functions) return std::nullopt;
  apriltag_family_t* fam = functions->create();
  const FamilyInfo info{static_cast<int>(fam->ncodes), static_cast<int>(fam->nbits)};
  functions->destroy(fam);
  return info;
}

std::optional<TagImage> tag_image(const std::string& family, int id) {
  const FamilyFunctions* functions = find_family(family);
  if (!functions) return std::nullopt;
  apriltag_family_t* fam = functions->create();
  std::optional<TagImage> out;
  if (id >= 0 && static_cast<uint32_t>(id) < fam->ncodes) {
    image_u8_t* im = apriltag_to_image(fam, id);
    TagImage t;
    t.cells = cv::Mat(im->height, im->width, CV_8UC1, im->buf, im->stride).clone();
    t.width_at_border = fam->width_at_border;
    t.total_width = fam->total_width;
    // Debian's libapriltag does not export image_u8_destroy; the image is two calloc'd blocks.
    std::free(im->buf);
    std::free(im);
    out = t;
  }
  functions->destroy(fam);
  return out;
}

struct AprilTagDetector::Impl {
  const FamilyFunctions* functions = nullptr;
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) functions->destroy(family);
  }
};

std::unique_ptr<AprilTagDetector> AprilTagDetector::create(const AprilTagOptions& options,
                                                           std::string* error) {
  if (!options.is_valid(error)) return nullptr;
  std::unique_ptr<AprilTagDetector> d(new AprilTagDetector());
  d->options_ = options;
  d->impl_ = std::make_unique<Impl>();
  d->impl_->functions = find_family(options.family);
  d->impl_->family = d->impl_->functions->create();
  d->impl_->detector = apriltag_detector_create();
  apriltag_detector_add_family_bits(d->impl_->detector, d->impl_->family, options.max_hamming);
  d->impl_->detector->quad_decimate = options.quad_decimate;
  d->impl_->detector->quad_sigma = options.quad_sigma;
  d->impl_->detector->nthreads = options.nthreads;
  d->impl_->detector->refine_edges = options.refine_edges;
  d->impl_->detector->decode_sharpening = options.decode_sharpening;
  return d;
}

AprilTagDetector::~AprilTagDetector() = default;

std::vector<TagDetection> AprilTagDetector::detect(const cv::Mat& gray) const {
  return detect(gray, {cv::Rect(0, 0, gray.cols, gray.rows)});
}

std::vector<TagDetection> AprilTagDetector::detect(const cv::Mat& gray,
                                                   const std::vector<cv::Rect>& regions,
                                                   const std::vector<float>& decimate) const {
  CV_Assert(gray.type() == CV_8UC1);
  std::vector<TagDetection> out;
  for (size_t r = 0; r < regions.size(); ++r) {
    cv::Rect region = regions[r];
    impl_->detector->quad_decimate =
        r < decimate.size() ? std::clamp(decimate[r], 1.0f, 16.0f) : options_.quad_decimate;
    region &= cv::Rect(0, 0, gray.cols, gray.rows);
    if (region.width < 8 || region.height < 8) continue;
    // Wrap the OpenCV buffer (a view of the region: libapriltag reads it through its stride).
    const cv::Mat view = gray(region);
    image_u8_t image{view.cols, view.rows, static_cast<int32_t>(view.step[0]),
                     const_cast<uint8_t*>(view.ptr<uint8_t>(0))};
    zarray_t* found = apriltag_detector_detect(impl_->detector, &image);
    for (int i = 0; i < zarray_size(found); ++i) {
      apriltag_detection_t* det = nullptr;
      zarray_get(found, i, &det);
      if (det->hamming > options_.max_hamming) continue;
      TagDetection t;
      t.family = options_.family;
      t.id = det->id;
      t.hamming = det->hamming;
      t.decision_margin = det->decision_margin;
      const cv::Point2d offset(region.x - kApriltagPixelCentre, region.y - kApriltagPixelCentre);
      for (int k = 0; k < 4; ++k) t.corners[k] = cv::Point2d(det->p[k][0], det->p[k][1]) + offset;
      t.centre = cv::Point2d(det->c[0], det->c[1]) + offset;
      out.push_back(t);
    }
    apriltag_detections_destroy(found);
  }
  impl_->detector->quad_decimate = options_.quad_decimate;
  // On the whole frame: an edge near a region's border keeps its full profile.
  if (options_.refine_corners)
    for (TagDetection& t : out)
      refine_tag_corners(gray, impl_->family->width_at_border, impl_->family->reversed_border, t);
  return out;
}

}  // namespace artrack::detect
