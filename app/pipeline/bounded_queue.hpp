// A bounded blocking queue between pipeline stages: push blocks while full, pop blocks while
// empty; close() wakes everyone and makes pop return false once drained.
#pragma once

#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <optional>

namespace artrack::app {

template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(size_t capacity) : capacity_(capacity) {}

  // False if the queue was closed (the item is dropped).
  bool push(T item) {
    std::unique_lock lock(mutex_);
    not_full_.wait(lock, [&] { return closed_ || items_.size() < capacity_; });
    if (closed_) return false;
    items_.push_back(std::move(item));
    not_empty_.notify_one();
    return true;
  }
  std::optional<T> pop() {
    std::unique_lock lock(mutex_);
    not_empty_.wait(lock, [&] { return closed_ || !items_.empty(); });
    if (items_.empty()) return std::nullopt;
    T item = std::move(items_.front());
    items_.pop_front();
    not_full_.notify_one();
    return item;
  }
  void close() {
    std::lock_guard lock(mutex_);
    closed_ = true;
    not_empty_.notify_all();
    not_full_.notify_all();
  }
  // A stage failed: what is queued is dropped and every push and pop returns at once.
  void abort() {
    std::lock_guard lock(mutex_);
    items_.clear();
    closed_ = true;
    not_empty_.notify_all();
    not_full_.notify_all();
  }

 private:
  size_t capacity_;
  std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::deque<T> items_;
  bool closed_ = false;
};

// Items pushed with consecutive sequence numbers, out of order, by several producers; pop
// returns them in order. A producer ahead of the consumer by `window` items waits.
template <typename T>
class OrderedQueue {
 public:
  explicit OrderedQueue(size_t window) : window_(window) {}

  bool push(long seq, T item) {
    std::unique_lock lock(mutex_);
    room_.wait(lock, [&] { return closed_ || seq < next_ + static_cast<long>(window_); });
    if (closed_) return false;
    items_.emplace(seq, std::move(item));
    ready_.notify_all();
    return true;
  }
  std::optional<T> pop() {
    std::unique_lock lock(mutex_);
    ready_.wait(lock, [&] { return items_.count(next_) || (closed_ && items_.empty()); });
    auto it = items_.find(next_);
    if (it == items_.end()) return std::nullopt;
    T item = std::move(it->second);
    items_.erase(it);
    ++next_;
    room_.notify_all();
    return item;
  }
  // Producers are done: pop drains what is left in order, then returns nullopt.
  void close() {
    std::lock_guard lock(mutex_);
    closed_ = true;
    ready_.notify_all();
    room_.notify_all();
  }
  // A stage failed: what is queued is dropped (the item the consumer waits for may never
  // come) and every push and pop returns at once.
  void abort() {
    std::lock_guard lock(mutex_);
    items_.clear();
    closed_ = true;
    ready_.notify_all();
    room_.notify_all();
  }

 private:
  size_t window_;
  std::mutex mutex_;
  std::condition_variable ready_, room_;
  std::map<long, T> items_;
  long next_ = 0;
  bool closed_ = false;
};

}  // namespace artrack::app
