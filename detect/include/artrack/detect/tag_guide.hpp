// Guided tag detection: where the tags of the last frames were, and so where to look in this
// one. A frame is either scanned whole or searched only in regions around each tag's predicted
// quad (its corners extrapolated from its last two detections), which at HD is a few percent
// of the frame.
//
// Determinism: the plan for frame f is made from the detections of frame f - lag (and
// f - 2 lag for the velocity) only, never "whatever finished last". With lag = the number of
// detection workers, a pipelined run (workers on consecutive frames) and a sequential one make
// the same plans and so the same poses; plan() waits until frame f - lag is recorded, which
// in a pipeline of that many workers is at most the time of one detection.
//
// Full scans: every `full_scan_every` frames (frame index multiple of it), when nothing was
// seen in frame f - lag, and when a tag that frame expected inside the image was not found,
// so a tag that enters the frame is found within full_scan_every frames and a lost one is
// searched for again at once (two frames later).
#pragma once

#include <condition_variable>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "artrack/detect/apriltag_detector.hpp"

namespace artrack::detect {

struct TagGuideOptions {
  bool enabled = true;
  int full_scan_every = 10;  // K, 1..1000 (1: every frame whole, i.e. no guidance)
  // Regions covering more of the frame than this are not worth it: the whole frame is scanned
  // (detection time grows with the area searched; the per-call overhead is small).
  double max_region_share = 0.8;
  bool is_valid(std::string* why) const;
};

// Why a frame is scanned whole (timing.json counts each).
enum class FullScanReason { guided_off, first_frames, scheduled, nothing_seen, tag_missed,
                            regions_too_large, not_guided };
inline constexpr int kFullScanReasons = 7;
const char* to_string(FullScanReason reason);

struct DetectionPlan {
  bool full = true;
  FullScanReason reason = FullScanReason::first_frames;  // when full
  std::vector<cv::Rect> regions;  // when not full; disjoint
  // Quad decimation per region, chosen from the smallest tag predicted in it (at least the
  // detector's own): a 150 px tag is segmented as reliably at 4 as a 40 px one at 2, in a
  // quarter of the time, and its corners are re-fitted on the full image either way.
  std::vector<float> decimate;
  // Tags predicted wholly inside the image: if one is not found, the next plan scans whole.
  std::vector<std::pair<std::string, int>> expected;  // family, id
};

class TagGuide {
 public:
  // base_decimate: the detector's quad_decimate; coarsen: regions of big tags may be segmented
  // at a coarser decimation (only when corners are re-fitted on the full image afterwards).
  TagGuide(const TagGuideOptions& options, cv::Size frame, int lag, float base_decimate = 2,
           bool coarsen = false);

  // The plan for frame `seq` (0, 1, ... in decoding order). Blocks until frame seq - lag is
  // recorded or skipped (no wait when it already is, as in a sequential run).
  DetectionPlan plan(long seq);
  // What frame `seq`'s detection found, under the plan it was given.
  void record(long seq, const DetectionPlan& plan, const std::vector<TagDetection>& found);
  // Frame `seq` was not detected (undecodable): the frames that wait for it scan whole.
  void skip(long seq);

  // Counters for the timing report.
  long guided_frames() const;
  long full_scans() const;
  std::map<std::string, long> full_scans_by_reason() const;

  // The region around one predicted quad: its bounding box grown by `margin` px on each side,
  // its origin on a multiple of 16 (so decimation and libapriltag's threshold tiles sample the
  // whole-frame scan's pixels),
  // clipped to the frame.
  static cv::Rect region_around(const std::array<cv::Point2d, 4>& quad, double margin,
                                cv::Size frame);
  // Overlapping or touching rectangles merged into their bounding boxes until none overlap.
  static std::vector<cv::Rect> merge(std::vector<cv::Rect> regions);

 private:
  struct Seen {
    std::string family;
    int id;
    std::array<cv::Point2d, 4> corners;
  };
  struct Record {
    bool skipped = false;
    bool missed = false;  // an expected tag was not found
    std::vector<Seen> seen;
  };
  DetectionPlan make_plan(long seq, const Record& base, const Record* before) const;

  TagGuideOptions options_;
  cv::Size frame_;
  int lag_;
  float base_decimate_;
  bool coarsen_;
  mutable std::mutex mutex_;
  std::condition_variable recorded_;
  std::map<long, Record> records_;  // the last few frames
  long guided_ = 0, full_ = 0;
  long by_reason_[kFullScanReasons] = {};
};

}  // namespace artrack::detect
