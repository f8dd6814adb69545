#include "pipeline/runner.hpp"

#include <atomic>
#include <thread>

#include "pipeline/bounded_queue.hpp"

namespace artrack::app {

bool run_stages(Stages& stages, FrameSource& frames, const RunControl& control,
                const std::function<void(Work&)>& sink, std::string* failure) {
  const auto stop = [&] { return control.stop && control.stop(); };
  const cv::Size frame_size = frames.size();  // before any frame is handed out
  if (!control.pipelined) {
    if (!stages.draw.init(failure)) return false;
    stages.track.prepare(frame_size);
    Work w;
    long seq = 0;
    const auto draw_and_sink = [&](Work& x) {
      if (!x.corrupt) stages.draw.process(x);
      sink(x);
      frames.recycle(std::move(x.frame));
    };
    while (frames.next(w, stop)) {
      w.seq = seq++;
      if (!w.corrupt)
        stages.detect[0].process(w);
      else
        stages.detect[0].skip(w);
      stages.track.push(std::move(w), draw_and_sink);
      w = Work{};
    }
    stages.track.flush(draw_and_sink);
    return true;
  }
  BoundedQueue<Work> decoded(control.queue_capacity), drawn(control.queue_capacity);
  OrderedQueue<Work> detected(control.queue_capacity + static_cast<int>(stages.detect.size()));
  std::atomic<bool> draw_failed{false};
  std::thread decode_thread([&] {
    Work w;
    long seq = 0;
    while (frames.next(w, stop)) {
      w.seq = seq++;
      if (!decoded.push(std::move(w))) break;
    }
    decoded.close();
  });
  std::vector<std::thread> detect_threads;
  std::atomic<int> detect_running{static_cast<int>(stages.detect.size())};
  for (auto& stage_worker : stages.detect)
    detect_threads.emplace_back([&, worker = &stage_worker] {
      while (auto w = decoded.pop()) {
        if (!w->corrupt) worker->process(*w);
        else worker->skip(*w);
        const long seq = w->seq;
        if (!detected.push(seq, std::move(*w))) break;
      }
      if (--detect_running == 0) detected.close();
    });
  std::thread draw_thread([&] {
    // The GL context lives on this thread.
    if (!stages.draw.init(failure)) {
      draw_failed = true;
      decoded.close();
      detected.close();
      drawn.close();
      return;
    }
    stages.track.prepare(frame_size);
    bool open = true;
    const auto draw_and_pass = [&](Work& x) {
      if (!open) return;
      if (!x.corrupt) stages.draw.process(x);
      open = drawn.push(std::move(x));
    };
    while (open) {
      auto w = detected.pop();
      if (!w) break;
      stages.track.push(std::move(*w), draw_and_pass);
    }
    stages.track.flush(draw_and_pass);
    drawn.close();
  });
  while (auto w = drawn.pop()) {
    sink(*w);
    frames.recycle(std::move(w->frame));
  }
  decode_thread.join();
  for (auto& t : detect_threads) t.join();
  draw_thread.join();
  return !draw_failed;
}

}  // namespace artrack::app
