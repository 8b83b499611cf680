// The back end of a lidar run: the main GraphSession on a thread of its own, fed the key frames
// in order through a bounded queue, so that on two cores its graph work overlaps the front
// end's next scans. The session sees the same key frames in the same order as direct calls
// would give it, so the results are the same; with `threaded` false it is called in line
// (backend.threaded: false).
#pragma once

#include <atomic>
#include <exception>
#include <functional>
#include <thread>
#include <vector>

#include "bounded_queue.h"
#include "fusemap/pipeline/run.h"
#include "graph_session.h"

namespace fusemap::pipeline {

class BackendThread {
 public:
  /// `before_keyframe` (may be empty) is called with each key frame's id before it is added.
  BackendThread(GraphSession& session, size_t capacity, bool threaded,
                std::function<void(int)> before_keyframe);
  ~BackendThread();
  BackendThread(const BackendThread&) = delete;
  BackendThread& operator=(const BackendThread&) = delete;

  /// Queues a key frame, waiting while the queue is full; rethrows what the back end threw.
  void Push(KeyFrameInput in);
  /// Waits until every queued key frame is in the graph; rethrows what the back end threw.
  void Drain();
  int loops() const { return loops_.load(); }
  /// True while the back-end thread is adding a key frame (never in line).
  bool busy() const { return busy_.load(std::memory_order_relaxed); }
  /// Back-end time of each key frame (complete after Drain()).
  const std::vector<double>& seconds() const { return seconds_; }
  /// Keeps each key frame once the session has it (for the ablation's replay), so that the key
  /// frames are moved through the queue and kept, not copied first. Call before the first Push.
  void KeepKeyFrames() { keep_ = true; }
  /// The kept key frames in order (after Drain()).
  std::vector<KeyFrameInput> TakeKeyFrames() { return std::move(kept_); }

 private:
  void Loop();
  void Run(KeyFrameInput& in);

  GraphSession& session_;
  const bool threaded_;
  const std::function<void(int)> before_keyframe_;
  BoundedQueue<KeyFrameInput> queue_;
  std::exception_ptr error_;  // written by the back end before it closes the queue
  std::atomic<int> loops_{0};
  std::atomic<bool> busy_{false};
  std::vector<double> seconds_;
  bool keep_ = false;
  std::vector<KeyFrameInput> kept_;  // the back end's own until Drain()
  std::thread thread_;  // started in the constructor body, once the members above exist
};

/// The main session's final solve, its notes (appended to result->notes) and its figures.
void FinishBackEnd(GraphSession* main, RunResult* result);

/// Back-end seconds per scan: each key frame's time on the scan that made it, 0 elsewhere.
std::vector<double> BackendSecondsPerScan(size_t scans, const std::vector<size_t>& keyframe_scan,
                                          const std::vector<double>& keyframe_s);

}  // namespace fusemap::pipeline
