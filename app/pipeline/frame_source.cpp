#include "pipeline/frame_source.hpp"

namespace artrack::app {

FrameSource::FrameSource(detect::VideoSource& source, cv::Mat first,
                         std::vector<std::pair<long, std::string>> undecodable_before,
                         long first_frame, long last_frame)
    : source_(source),
      first_(std::move(first)),
      undecodable_(std::move(undecodable_before)),
      first_frame_(first_frame),
      last_frame_(last_frame),
      index_(static_cast<long>(undecodable_.size())) {}

int FrameSource::read(FrameRecord& w) {
  if (last_frame_ >= 0 && index_ >= last_frame_) return -1;
  const auto t0 = Clock::now();
  const double c_start = thread_cpu_ms();
  if (!undecodable_.empty()) {
    w = FrameRecord{};
    w.index = undecodable_.front().first;
    w.corrupt = true;
    w.corrupt_name = undecodable_.front().second;
    w.corrupt_reason = "cannot decode this frame";
    undecodable_.erase(undecodable_.begin());
    w.started = t0;
    return w.index < first_frame_ ? 0 : 1;
  }
  detect::ReadStatus s;
  w = FrameRecord{};
  if (first_pending_) {
    first_pending_ = false;
    s = detect::ReadStatus::frame;
    w.frame = first_;
  } else {
    {
      std::lock_guard<std::mutex> lock(spare_mutex_);
      if (!spare_.empty()) {
        w.frame = std::move(spare_.back());
        spare_.pop_back();
      }
    }
    s = source_.read(w.frame);
  }
  if (s == detect::ReadStatus::end) return -1;
  w.cpu.decode = thread_cpu_ms() - c_start;
  w.index = index_++;
  w.time_s = static_cast<double>(w.index) / source_.fps();
  w.started = t0;
  w.times.decode = ms_between(t0, Clock::now());
  if (s == detect::ReadStatus::corrupt) {
    w.corrupt = true;
    w.corrupt_name = source_.current_name();
    w.corrupt_reason = "cannot decode this frame";
  } else if (w.frame.size() != first_.size()) {
    // Every stage assumes the calibration's size (the compositor writes into the frame): a
    // frame of another size is skipped, counted and named, and absent from every output.
    w.corrupt = true;
    w.corrupt_name = source_.current_name();
    w.corrupt_reason = "frame is " + std::to_string(w.frame.cols) + "x" +
                       std::to_string(w.frame.rows) + ", not the calibration's " +
                       std::to_string(first_.cols) + "x" + std::to_string(first_.rows);
    w.frame.release();
  }
  return w.index < first_frame_ ? 0 : 1;
}

void FrameSource::recycle(cv::Mat&& frame) {
  // Not the first frame's buffer (first_ shares it), nor one a caller still holds.
  if (frame.empty() || frame.u == nullptr || frame.u->refcount != 1 || frame.size() != first_.size() ||
      frame.type() != first_.type() || !frame.isContinuous())
    return;
  std::lock_guard<std::mutex> lock(spare_mutex_);
  if (spare_.size() < kSpareFrames) spare_.push_back(std::move(frame));
}

}  // namespace artrack::app
