#include "artrack/detect/tag_guide.hpp"

#include "artrack/detect/calibration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/calib3d.hpp>

namespace artrack::detect {

namespace {

double longest_side(const std::array<cv::Point2d, 4>& q) {
  double side = 0;
  for (int k = 0; k < 4; ++k) side = std::max(side, cv::norm(q[(k + 1) % 4] - q[k]));
  return side;
}

// A plan that waits longer than this for frame f - lag scans whole instead: a safety net (the
// wait is for a frame another worker holds, one detection long), never reached in a run.
constexpr auto kLongestWait = std::chrono::seconds(30);

}  // namespace

std::vector<PredictedTag> predict_tag_quads(const std::vector<TargetModel>& targets,
                                            const Camera& camera,
                                            const std::vector<TagDetection>& found) {
  std::vector<PredictedTag> out;
  for (const TagDetection& t : found) out.push_back({t.family, t.id, t.corners, true});
  const cv::Mat k = camera_matrix(camera), dist = distortion_vector(camera);
  for (const Correspondences& c : match_tags(targets, found)) {
    const TargetModel& model = *c.model;
    if (model.kind != TargetModel::Kind::tags || c.tags_seen == 0) continue;
    if (static_cast<int>(model.tags.size()) == c.tags_seen) continue;  // nothing hidden
    // Coplanar object points (a board, one tag, tags on one face): IPPE; otherwise SQPnP.
    std::vector<cv::Point3d> object;
    for (const Vec3& p : c.object) object.emplace_back(p.x(), p.y(), p.z());
    cv::Mat centred(static_cast<int>(object.size()), 3, CV_64F);
    cv::Point3d mean(0, 0, 0);
    for (const auto& p : object) mean += p;
    mean *= 1.0 / static_cast<double>(object.size());
    double extent = 0;
    for (int i = 0; i < centred.rows; ++i) {
      const cv::Point3d d = object[static_cast<size_t>(i)] - mean;
      centred.at<double>(i, 0) = d.x, centred.at<double>(i, 1) = d.y, centred.at<double>(i, 2) = d.z;
      extent = std::max(extent, cv::norm(d));
    }
    cv::Mat sv;
    cv::SVD::compute(centred, sv, cv::SVD::NO_UV);
    const bool planar = sv.at<double>(2) <= 1e-6 * std::max(extent, 1e-12) * std::sqrt(centred.rows);
    cv::Mat rvec, tvec;
    bool ok = false;
    try {
      ok = cv::solvePnP(object, c.image_px, k, dist, rvec, tvec, false,
                        planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_SQPNP);
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok) continue;
    cv::Mat rot;
    cv::Rodrigues(rvec, rot);
    Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r(i, j) = rot.at<double>(i, j);
    const Pose cam_from_target(r, Vec3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
    for (const TagPlacement& tag : model.tags) {
      const bool seen = std::any_of(found.begin(), found.end(), [&](const TagDetection& d) {
        return d.id == tag.id && d.family == model.family;
      });
      if (seen) continue;
      const Pose cam_from_tag = cam_from_target * tag.target_from_tag;
      // Facing the camera: the tag's z (out of its printed face) against the line of sight.
      const Vec3 normal = cam_from_tag.rotation.col(2);
      if (normal.dot(cam_from_tag.translation) >= 0) continue;
      PredictedTag p{model.family, tag.id, {}, false};
      bool in_front = true;
      for (int q = 0; q < 4; ++q) {
        const Vec3 x = cam_from_tag * tag_corner(tag.size, q);
        if (!(x.z() > 1e-6)) {
          in_front = false;
          break;
        }
        const Vec2 px = camera.project(x);
        p.quad[static_cast<size_t>(q)] = {px.x(), px.y()};
      }
      if (in_front) out.push_back(p);
    }
  }
  return out;
}

const char* to_string(FullScanReason reason) {
  switch (reason) {
    case FullScanReason::guided_off: return "guided_off";
    case FullScanReason::first_frames: return "first_frames";
    case FullScanReason::scheduled: return "scheduled";
    case FullScanReason::nothing_seen: return "nothing_seen";
    case FullScanReason::tag_missed: return "tag_missed";
    case FullScanReason::regions_too_large: return "regions_too_large";
    case FullScanReason::not_guided: return "not_guided";
  }
  return "?";
}

bool TagGuideOptions::is_valid(std::string* why) const {
  if (full_scan_every < 1 || full_scan_every > 1000) {
    if (why) *why = "full_scan_every must be in 1..1000";
    return false;
  }
  if (!(max_region_share > 0 && max_region_share <= 1)) {
    if (why) *why = "max_region_share must be in (0, 1]";
    return false;
  }
  return true;
}

TagGuide::TagGuide(const TagGuideOptions& options, cv::Size frame, int lag, float base_decimate)
    : options_(options),
      frame_(frame),
      lag_(std::max(1, lag)),
      base_decimate_(base_decimate) {}

cv::Rect TagGuide::region_around(const std::array<cv::Point2d, 4>& quad, double margin,
                                 cv::Size frame) {
  double x0 = quad[0].x, x1 = quad[0].x, y0 = quad[0].y, y1 = quad[0].y;
  for (const auto& p : quad) {
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  if (!(std::isfinite(x0) && std::isfinite(x1) && std::isfinite(y0) && std::isfinite(y1)))
    return {};
  const auto clamp = [](double v, int hi) {
    return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(hi)));
  };
  // libapriltag thresholds in 4x4 tiles of the decimated image: with the origin on a multiple
  // of 16 the tiles fall where the whole-frame scan's do (decimate 1, 2 and 4).
  const int left = clamp(std::floor(x0 - margin), frame.width) / 16 * 16;
  const int top = clamp(std::floor(y0 - margin), frame.height) / 16 * 16;
  const int right = clamp(std::ceil(x1 + margin) + 1, frame.width);
  const int bottom = clamp(std::ceil(y1 + margin) + 1, frame.height);
  if (right <= left || bottom <= top) return {};
  return {left, top, right - left, bottom - top};
}

std::vector<cv::Rect> TagGuide::merge(std::vector<cv::Rect> regions) {
  regions.erase(std::remove_if(regions.begin(), regions.end(),
                               [](const cv::Rect& r) { return r.area() <= 0; }),
                regions.end());
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t i = 0; i < regions.size() && !merged; ++i)
      for (size_t j = i + 1; j < regions.size() && !merged; ++j) {
        // Touching counts: a tag across the seam would be in neither.
        const cv::Rect grown(regions[i].x - 1, regions[i].y - 1, regions[i].width + 2,
                             regions[i].height + 2);
        if ((grown & regions[j]).area() > 0) {
          regions[i] |= regions[j];
          regions.erase(regions.begin() + static_cast<long>(j));
          merged = true;
        }
      }
  }
  return regions;
}

std::vector<TagDetection> TagGuide::detect(const AprilTagDetector& detector, const cv::Mat& gray,
                                           const DetectionPlan& plan,
                                           const std::function<void(const cv::Rect&)>& prepare) const {
  if (plan.full) return detector.detect(gray);
  std::vector<TagDetection> found = detector.detect(gray, plan.regions, plan.decimate);
  const double reach = 8 * base_decimate_ + 4;
  const cv::Rect image(0, 0, gray.cols, gray.rows);
  std::vector<cv::Rect> searched = plan.regions;
  // Twice at most: a search again that is cut again (a quad found far off) goes round once more.
  for (int round = 0; round < 2; ++round) {
    std::vector<cv::Rect> again;
    std::vector<std::pair<std::string, int>> cut;  // the tags searched again
    for (const TagDetection& t : found) {
      double x0 = t.corners[0].x, x1 = x0, y0 = t.corners[0].y, y1 = y0;
      for (const auto& p : t.corners)
        x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
      // Inside a searched region with the reach around it, where the region's edge is not the
      // image's.
      bool clear = false;
      for (const cv::Rect& r : searched) {
        if (!r.contains(cv::Point(static_cast<int>(t.centre.x), static_cast<int>(t.centre.y))))
          continue;
        clear = (r.x == 0 || x0 - reach >= r.x) && (r.y == 0 || y0 - reach >= r.y) &&
                (r.br().x == image.width || x1 + reach < r.br().x) &&
                (r.br().y == image.height || y1 + reach < r.br().y);
        if (clear) break;
      }
      if (clear) continue;
      again.push_back(region_around(t.corners, longest_side(t.corners) + reach, gray.size()));
      cut.emplace_back(t.family, t.id);
    }
    if (again.empty()) break;
    again = merge(std::move(again));
    if (prepare)
      for (const cv::Rect& r : again) prepare(r);
    const std::vector<TagDetection> more =
        detector.detect(gray, again, std::vector<float>(again.size(), base_decimate_));
    // A tag searched again is what the new search found of it (nothing: dropped); a tag the new
    // search found that was not there before is added; the others stay as they were.
    std::vector<TagDetection> kept;
    const auto was_cut = [&](const TagDetection& t) {
      return std::any_of(cut.begin(), cut.end(), [&](const auto& c) {
        return c.second == t.id && c.first == t.family;
      });
    };
    const auto was_found = [&](const TagDetection& t) {
      return std::any_of(found.begin(), found.end(), [&](const TagDetection& x) {
        return x.id == t.id && x.family == t.family;
      });
    };
    for (const TagDetection& t : found)
      if (!was_cut(t)) kept.push_back(t);
    for (const TagDetection& m : more)
      if (was_cut(m) || !was_found(m)) kept.push_back(m);
    found = std::move(kept);
    searched.insert(searched.end(), again.begin(), again.end());
  }
  return found;
}

DetectionPlan TagGuide::make_plan(long seq, const Record& base, const Record* before) const {
  DetectionPlan plan;
  const auto whole = [&](FullScanReason reason) {
    plan.reason = reason;
    return plan;
  };
  if (!options_.enabled || options_.full_scan_every == 1) return whole(FullScanReason::guided_off);
  if (seq % options_.full_scan_every == 0) return whole(FullScanReason::scheduled);
  if (base.skipped || base.seen.empty()) return whole(FullScanReason::nothing_seen);
  if (base.missed) return whole(FullScanReason::tag_missed);
  std::vector<cv::Rect> regions;
  const cv::Rect image(0, 0, frame_.width, frame_.height);
  const auto find = [](const Record& r, const Seen& s) -> const Seen* {
    for (const auto* list : {&r.seen, &r.hidden})
      for (const Seen& b : *list)
        if (b.id == s.id && b.family == s.family) return &b;
    return nullptr;
  };
  const auto search = [&](const Seen& s, bool detected) {
    // Constant image velocity of each corner over the lag (the last two records).
    std::array<cv::Point2d, 4> predicted = s.corners;
    double motion = -1;  // unknown
    if (const Seen* b = before ? find(*before, s) : nullptr) {
      motion = 0;
      for (int k = 0; k < 4; ++k) {
        const cv::Point2d d = s.corners[k] - b->corners[k];
        predicted[k] = s.corners[k] + d;
        motion = std::max(motion, cv::norm(d));
      }
    }
    const double side = longest_side(predicted);
    if (!(side >= 4) || !std::isfinite(side)) return;
    // A third of a side around the quad (the one-cell white border libapriltag needs is an
    // eighth to a tenth of it; the rest is for the quad's change of scale), three quarters of
    // the motion again for acceleration; a whole side when the motion is not known (the tag
    // was not in the record before). Then what libapriltag's segmentation reads around a
    // boundary pixel, so that it thresholds and fits the quad as the whole-frame scan does: its
    // threshold is the extrema of 4x4 tiles of the decimated image spread over their 3x3
    // neighbours (two tiles, 8 decimated pixels, beyond the tag's white border).
    const double reach = 8 * base_decimate_ + 4;
    const double margin = motion < 0 ? std::max(side, reach) : 0.3 * side + 0.75 * motion + reach;
    const cv::Rect r = region_around(predicted, margin, frame_);
    if (r.area() <= 0) return;
    regions.push_back(r);
    if (!detected) return;  // a hidden tag is searched, not expected
    bool inside = true;
    for (const auto& p : predicted)
      inside = inside && p.x >= 2 && p.y >= 2 && p.x <= frame_.width - 3 && p.y <= frame_.height - 3;
    if (inside) plan.expected.emplace_back(s.family, s.id);
  };
  for (const Seen& s : base.seen) search(s, true);
  for (const Seen& s : base.hidden) search(s, false);
  regions = merge(std::move(regions));
  // The whole-frame scan's decimation in every region: libapriltag's quad, and so the corner
  // re-fit that starts from it, depend on it (a region of big tags segmented at 4 where the
  // scan used 2 gave corners up to 0.0125 px apart on rendered boards, under 0.001 at the same
  // decimation: tests/detect/guided_corners_test.cpp).
  plan.decimate.assign(regions.size(), base_decimate_);
  double area = 0;
  for (const auto& r : regions) area += r.area();
  if (regions.empty() || area > options_.max_region_share * image.area()) {
    plan.expected.clear();
    return whole(FullScanReason::regions_too_large);
  }
  plan.full = false;
  plan.regions = std::move(regions);
  return plan;
}

DetectionPlan TagGuide::plan(long seq) {
  std::unique_lock<std::mutex> lock(mutex_);
  DetectionPlan plan;
  if (!options_.enabled) plan.reason = FullScanReason::guided_off;
  if (options_.enabled && seq >= lag_) {
    const long base_seq = seq - lag_;
    const bool ready = recorded_.wait_for(lock, kLongestWait, [&] {
      return records_.count(base_seq) > 0;
    });
    if (ready) {
      const auto before = records_.find(base_seq - lag_);
      plan = make_plan(seq, records_.at(base_seq),
                       before == records_.end() ? nullptr : &before->second);
    } else {
      plan.reason = FullScanReason::not_guided;
    }
  }
  ++(plan.full ? full_ : guided_);
  if (plan.full) ++by_reason_[static_cast<int>(plan.reason)];
  return plan;
}

void TagGuide::record(long seq, const DetectionPlan& plan, const std::vector<TagDetection>& found) {
  Record r;
  for (const auto& t : found) r.seen.push_back({t.family, t.id, t.corners});
  if (predictor_ && !found.empty())
    for (const PredictedTag& p : predictor_(found)) {
      if (p.detected) continue;
      const bool dup = std::any_of(r.seen.begin(), r.seen.end(), [&](const Seen& s) {
        return s.id == p.id && s.family == p.family;
      });
      if (!dup) r.hidden.push_back({p.family, p.id, p.quad});
    }
  for (const auto& expected : plan.expected) {
    const bool got = std::any_of(found.begin(), found.end(), [&](const TagDetection& t) {
      return t.id == expected.second && t.family == expected.first;
    });
    r.missed = r.missed || !got;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  records_[seq] = std::move(r);
  // Plans read the records lag and 2 lag back; in a pipeline frames finish a little out of
  // order, so a few more are kept.
  while (!records_.empty() && records_.begin()->first < seq - 4 * lag_ - 8)
    records_.erase(records_.begin());
  recorded_.notify_all();
}

void TagGuide::skip(long seq) {
  std::lock_guard<std::mutex> lock(mutex_);
  records_[seq].skipped = true;
  recorded_.notify_all();
}

long TagGuide::guided_frames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return guided_;
}

std::map<std::string, long> TagGuide::full_scans_by_reason() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::map<std::string, long> out;
  for (int r = 0; r < kFullScanReasons; ++r)
    if (by_reason_[r] > 0) out[to_string(static_cast<FullScanReason>(r))] = by_reason_[r];
  return out;
}

long TagGuide::full_scans() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return full_;
}

}  // namespace artrack::detect
