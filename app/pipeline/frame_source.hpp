// The decoding end of the pipeline: frames of a video source in order, as FrameRecords, with
// the first decodable frame (already read to check its size) handed out first, undecodable frames
// and frames of another size marked to be skipped, and the decoded-frame range applied.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "artrack/detect/video_source.hpp"
#include "pipeline/stages.hpp"

namespace artrack::app {

class FrameSource {
 public:
  // first: the first decodable frame, already read; undecodable_before: the (index, name) of the
  // frames before it that could not be decoded. [first_frame, last_frame): the range (last < 0:
  // to the end).
  FrameSource(detect::VideoSource& source, cv::Mat first,
              std::vector<std::pair<long, std::string>> undecodable_before, long first_frame,
              long last_frame);
  // The next frame in the range, or false at its end or once stop() returns true.
  template <typename Stop>
  bool next(FrameRecord& w, const Stop& stop) {
    for (;;) {
      if (stop()) return false;
      const int got = read(w);
      if (got < 0) return false;
      if (got > 0) return true;
    }
  }
  double fps() const { return source_.fps(); }
  cv::Size size() const { return first_.size(); }
  // A frame's buffer handed back once its frame is written (from any thread): the next frames
  // are decoded into it instead of into fresh memory. A frame is a few MB, which the allocator
  // maps and unmaps: at 720p half of the run's page faults were the decoder's copy into new
  // frames. Only a buffer nobody else holds is kept. No more buffers exist than frames were in
  // flight at once (the decoder takes a spare before it allocates); kSpareFrames only bounds it.
  void recycle(cv::Mat&& frame);

 private:
  int read(FrameRecord& w);  // 1: a frame in range, 0: one before the range, -1: the end

  detect::VideoSource& source_;
  cv::Mat first_;
  std::vector<std::pair<long, std::string>> undecodable_;
  long first_frame_, last_frame_;
  long index_ = 0;
  bool first_pending_ = true;
  static constexpr size_t kSpareFrames = 64;
  std::mutex spare_mutex_;
  std::vector<cv::Mat> spare_;
};

}  // namespace artrack::app
