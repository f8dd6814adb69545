#include "pipeline/runner.hpp"

#include <atomic>
#include <cstdio>
#include <cstring>
#include <exception>
#include <mutex>
#include <new>
#include <opencv2/core.hpp>
#include <thread>

#include "pipeline/bounded_queue.hpp"

namespace artrack::app {

namespace {

// A stage's failure message, written into a fixed buffer: the failure is often an allocation
// failure, and a handler that allocated (a std::string) threw again from the stage's thread,
// which ends the process through std::terminate (SIGABRT).
constexpr size_t kFailureChars = 512;

// "overlay: <step> failed: <what the exception says>" on one line, without allocating.
void describe(const char* step, const std::exception_ptr& e, char (&out)[kFailureChars]) noexcept {
  const char* what = "an unknown exception";
  const char* detail = "";
  try {
    std::rethrow_exception(e);
  } catch (const std::bad_alloc&) {
    what = "out of memory";
  } catch (const cv::Exception& x) {
    // OpenCV's what() spans lines and names its own source file; its code and err say it.
    if (x.code == cv::Error::StsNoMem) {
      what = "out of memory: ";
      detail = x.err.c_str();
    } else {
      what = x.what();
    }
  } catch (const std::exception& x) {
    what = x.what();
  } catch (...) {
  }
  std::snprintf(out, kFailureChars, "overlay: %s failed: %s%s", step, what, detail);
  for (char* c = out; *c; ++c)
    if (*c == '\n' || *c == '\r') *c = ' ';
  for (size_t n = std::strlen(out); n > 0 && out[n - 1] == ' '; --n) out[n - 1] = '\0';
}

}  // namespace

// Long (about 135 lines): the sequential loop and the pipelined one (its threads, queues and
// the guard that fails the run when a thread cannot start) share the stop check, the failure
// text and the step names the out-of-memory message reports; apart, each half repeats them.
bool run_stages(Stages& stages, FrameSource& frames, const RunControl& control,
                const std::function<void(FrameRecord&)>& sink, std::string* failure) {
  const auto stop = [&] { return control.stop && control.stop(); };
  const cv::Size frame_size = frames.size();  // before any frame is handed out
  if (!control.pipelined) try {
    if (!stages.render.init(failure, stop)) return false;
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
    char message[kFailureChars];
    describe("a stage", std::current_exception(), message);
    *failure = message;  // on the calling thread: an allocation failure here reaches main's net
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
  char stage_failure[kFailureChars] = "";
  const auto fail = [&](const char* stage_name) noexcept {
    {
      const std::lock_guard lock(failure_mutex);
      if (stage_failure[0] == '\0') describe(stage_name, std::current_exception(), stage_failure);
    }
    draw_failed = true;
    decoded.abort();
    detected.abort();
    drawn.abort();
  };
  // Every thread is started through `start`: one that cannot be started (pthread_create fails
  // when memory is short) fails the run like a stage, and those already running are joined
  // (a joinable std::thread destroyed by the exception would call std::terminate).
  std::vector<std::thread> threads;
  threads.reserve(stages.detect.size() + 2);
  const auto start = [&](auto body) {
    try {
      threads.emplace_back(std::move(body));
      return true;
    } catch (...) {
      fail("starting the stages' threads");
      return false;
    }
  };
  std::atomic<int> detect_running{static_cast<int>(stages.detect.size())};
  bool started = start([&] {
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
  for (auto& stage_worker : stages.detect)
    started = started && start([&, worker = &stage_worker] {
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
  started = started && start([&] {
    const char* step = "starting the renderer (GL context, textures)";
    try {
      // The GL context lives on this thread.
      if (!stages.render.init(failure, stop)) {
        draw_failed = true;
        decoded.close();
        detected.close();
        drawn.close();
        return;
      }
      step = "preparing the trackers";
      stages.pose.prepare(frame_size);
      step = "tracking or drawing";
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
      fail(step);
    }
  });
  if (started) try {
      while (auto w = drawn.pop()) {
        sink(*w);
        frames.recycle(std::move(w->frame));
      }
    } catch (...) {
      fail("writing");
    }
  for (auto& t : threads) t.join();
  if (stage_failure[0] != '\0') *failure = stage_failure;
  return !draw_failed;
}

}  // namespace artrack::app
