// Guided tag detection: where the tags of the last frames were, and so where to look in this
// one. A frame is either scanned whole or searched only in regions around each tag's predicted
// quad, which at HD is a few percent of the frame. With a predictor (set_predictor, the
// pipeline's: predict_tag_quads), every tag of every target the frame's detections give a pose
// for is predicted from that pose, hidden tags included, so that a tag coming out from behind
// an occluder is searched, and found, in the first frame it is whole in view; without one,
// only the tags detected. Each predicted quad's corners are extrapolated from the last two
// records (constant image velocity).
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
#include <functional>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/targets.hpp"

namespace artrack::detect {

struct TagGuideOptions {
  bool enabled = true;
  int full_scan_every = 10;  // K, 1..1000 (1: every frame whole, i.e. no guidance)
  // Regions covering more of the frame than this are not worth it: the whole frame is scanned
  // (detection time grows with the area searched; the per-call overhead is small).
  double max_region_share = 0.8;
  bool is_valid(std::string* why = nullptr) const;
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
  // Quad decimation per region: the whole-frame scan's (base_decimate), so that a tag found by
  // both gets the same corners.
  std::vector<float> decimate;
  // Tags detected in the plan's base frame and predicted wholly inside the image: if one is not
  // found, the next plan scans whole. (Hidden tags predicted from their target's pose are
  // searched, not expected: an occluder may still hide them.)
  std::vector<std::pair<std::string, int>> expected;  // family, id
};

// One tag where a frame's detections put it: detected (its corners) or predicted from its
// target's pose in that frame (hidden: not detected).
struct PredictedTag {
  std::string family;
  int id = -1;
  std::array<cv::Point2d, 4> quad;  // pixels, libapriltag's corner order
  bool detected = false;
};
// From one frame's detections, the tags to search for in the frames that follow.
using TagPredictor = std::function<std::vector<PredictedTag>(const std::vector<TagDetection>&)>;

// Every detected tag as it was found, and for each `tags` target (board or object) seen, every
// other tag of it projected through `camera` (distortion included) from the target's pose
// fitted to its detected corners (IPPE on one tag or a plane of tags, SQPnP otherwise): tags
// behind the camera or turned away from it are left out. tag_family targets: the detected
// tags alone (a hidden tag of a family is no target). Thread-safe (no state).
std::vector<PredictedTag> predict_tag_quads(const std::vector<TargetModel>& targets,
                                            const Camera& camera,
                                            const std::vector<TagDetection>& found);

class TagGuide {
 public:
  // base_decimate: the detector's quad_decimate, used in every region as in the whole-frame
  // scan (the same quads, so the same re-fitted corners).
  TagGuide(const TagGuideOptions& options, cv::Size frame, int lag, float base_decimate = 2);

  // Called on each record (on the recording thread, outside the guide's lock): its hidden tags
  // are searched (not expected) in the plans made from that record. Set before the first plan.
  void set_predictor(TagPredictor predictor) { predictor_ = std::move(predictor); }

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

  // Detection under `plan`: the whole frame, or its regions. A tag found in a region within
  // `reach` px of the region's edge (other than the image's edge) may have been cut by it (a
  // prediction off after a jerk of the camera: libapriltag then fits the quad to what is left,
  // pixels off): it is searched again, in this frame, in a region around what was found (a
  // side and the reach beyond it), and what that search finds replaces it. prepare(r) is called
  // before a region is searched that the plan did not have (the pipeline converts its pixels
  // to grey there).
  std::vector<TagDetection> detect(const AprilTagDetector& detector, const cv::Mat& gray,
                                   const DetectionPlan& plan,
                                   const std::function<void(const cv::Rect&)>& prepare = {}) const;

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
    std::vector<Seen> hidden;  // predicted, not detected
  };
  DetectionPlan make_plan(long seq, const Record& base, const Record* before) const;

  TagGuideOptions options_;
  cv::Size frame_;
  int lag_;
  float base_decimate_;
  TagPredictor predictor_;
  mutable std::mutex mutex_;
  std::condition_variable recorded_;
  std::map<long, Record> records_;  // the last few frames
  long guided_ = 0, full_ = 0;
  long by_reason_[kFullScanReasons] = {};
};

}  // namespace artrack::detect
