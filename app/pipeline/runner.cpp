#include "pipeline/runner.hpp"

#include <atomic>
#include <exception>
#include <mutex>
#include <new>
#include <thread>

#include "pipeline/bounded_queue.hpp"

namespace artrack::app {

namespace {

// What an exception from a stage says, for the run's failure message.
std::string describe(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (const std::bad_alloc&) {
    return "out of memory";
  } catch (const std::exception& x) {
    return x.what();
  } catch (...) {
    return "an unknown exception";
  }
}

}  // namespace

bool run_stages(Stages& stages, FrameSource& frames, const RunControl& control,
                const std::function<void(FrameRecord&)>& sink, std::string* failure) {
  const auto stop = [&] { return control.stop && control.stop(); };
  const cv::Size frame_size = frames.size();  // before any frame is handed out
  if (!control.pipelined) try {
    if (!stages.render.init(failure)) return false;
    stages.pose.prepare(frame_size);
    FrameRecord w;
    long seq = 0;
    const auto draw_and_sink = [&](FrameRecord& x) {
      if (!x.corrupt) stages.render.process(x);
      sink(x);
      frames.recycle(std::move(x.frame));
    };
    while (frames.next(w, stop)) {
      w.seq = seq++;
      if (!w.corrupt)
        stages.detect[0].process(w);
      else
        stages.detect[0].skip(w);
      stages.pose.push(std::move(w), draw_and_sink);
      w = FrameRecord{};
    }
    stages.pose.flush(draw_and_sink);
    return true;
  } catch (...) {
    *failure = "overlay: a stage failed: " + describe(std::current_exception());
    return false;
  }
  BoundedQueue<FrameRecord> decoded(control.queue_capacity), drawn(control.queue_capacity);
  OrderedQueue<FrameRecord> detected(control.queue_capacity +
                                     static_cast<int>(stages.detect.size()));
  std::atomic<bool> draw_failed{false};
  // An exception in a stage (an allocation failure, say) would end the process through
  // std::terminate (SIGABRT) from its thread: it is caught there, every queue is aborted so
  // that the other stages return, and the run fails with its message.
  std::mutex failure_mutex;
  std::string stage_failure;
  const auto fail = [&](const char* stage_name) {
    {
      const std::lock_guard lock(failure_mutex);
      if (stage_failure.empty())
        stage_failure = std::string("overlay: ") + stage_name +
                        " failed: " + describe(std::current_exception());
    }
    draw_failed = true;
    decoded.abort();
    detected.abort();
    drawn.abort();
  };
  std::thread decode_thread([&] {
    try {
      FrameRecord w;
      long seq = 0;
      while (frames.next(w, stop)) {
        w.seq = seq++;
        if (!decoded.push(std::move(w))) break;
      }
    } catch (...) {
      fail("decoding");
    }
    decoded.close();
  });
  std::vector<std::thread> detect_threads;
  std::atomic<int> detect_running{static_cast<int>(stages.detect.size())};
  for (auto& stage_worker : stages.detect)
    detect_threads.emplace_back([&, worker = &stage_worker] {
      try {
        while (auto w = decoded.pop()) {
          if (!w->corrupt) worker->process(*w);
          else worker->skip(*w);
          const long seq = w->seq;
          if (!detected.push(seq, std::move(*w))) break;
        }
      } catch (...) {
        fail("detection");
      }
      if (--detect_running == 0) detected.close();
    });
  std::thread draw_thread([&] {
    try {
      // The GL context lives on this thread.
      if (!stages.render.init(failure)) {
        draw_failed = true;
        decoded.close();
        detected.close();
        drawn.close();
        return;
      }
      stages.pose.prepare(frame_size);
      bool open = true;
      const auto draw_and_pass = [&](FrameRecord& x) {
        if (!open) return;
        if (!x.corrupt) stages.render.process(x);
        open = drawn.push(std::move(x));
      };
      while (open) {
        auto w = detected.pop();
        if (!w) break;
        stages.pose.push(std::move(*w), draw_and_pass);
      }
      stages.pose.flush(draw_and_pass);
      drawn.close();
    } catch (...) {
      fail("tracking or drawing");
    }
  });
  try {
    while (auto w = drawn.pop()) {
      sink(*w);
      frames.recycle(std::move(w->frame));
    }
  } catch (...) {
    fail("writing");
  }
  decode_thread.join();
  for (auto& t : detect_threads) t.join();
  draw_thread.join();
  if (!stage_failure.empty()) *failure = stage_failure;
  return !draw_failed;
}

}  // namespace artrack::app
