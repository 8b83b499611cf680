// A first-in, first-out queue between two threads that holds at most `capacity` items: the
// producer waits while it is full, the consumer while it is empty, and closing it wakes both.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <utility>

namespace fusemap::pipeline {

template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(size_t capacity) : capacity_(capacity) {}
  BoundedQueue(const BoundedQueue&) = delete;
  BoundedQueue& operator=(const BoundedQueue&) = delete;

  /// Appends `item`, waiting while the queue is full; false (the item dropped) once it is closed.
  bool Push(T item) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return items_.size() < capacity_ || closed_; });
    if (closed_) return false;
    items_.push_back(std::move(item));
    changed_.notify_all();
    return true;
  }
  /// Takes the oldest item, waiting while the queue is empty; false once it is closed and empty.
  bool Pop(T* out) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return !items_.empty() || closed_; });
    if (items_.empty()) return false;
    *out = std::move(items_.front());
    items_.pop_front();
    changed_.notify_all();
    return true;
  }
  /// No more pushes; the items already in are still popped unless `discard`.
  void Close(bool discard) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
      if (discard) items_.clear();
    }
    changed_.notify_all();
  }

 private:
  const size_t capacity_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<T> items_;
  bool closed_ = false;
};

}  // namespace fusemap::pipeline
