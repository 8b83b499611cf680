#include "backend_stage.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <utility>

#include "fusemap/core/error.h"
#include "run_setup.h"

namespace fusemap::pipeline {

BackendThread::BackendThread(GraphSession& session, size_t capacity, bool threaded,
                             std::function<void(int)> before_keyframe)
    : session_(session),
      threaded_(threaded),
      before_keyframe_(std::move(before_keyframe)),
      queue_(capacity) {
  if (threaded_) thread_ = std::thread([this] { Loop(); });
}

BackendThread::~BackendThread() {
  queue_.Close(/*discard=*/true);
  if (thread_.joinable()) thread_.join();
}

void BackendThread::Push(KeyFrameInput in) {
  if (!threaded_) {
    Run(in);
    return;
  }
  // Only a failed back end closes the queue while the front end still pushes; it records its
  // error before closing, and the queue's lock orders the two.
  if (!queue_.Push(std::move(in))) {
    if (error_) std::rethrow_exception(error_);
    throw Error("back end: key frame pushed after the queue was closed");
  }
}

void BackendThread::Drain() {
  if (!threaded_) return;
  queue_.Close(/*discard=*/false);
  thread_.join();
  if (error_) std::rethrow_exception(error_);
}

void BackendThread::Loop() {
  // Below the front end in the scheduler (nice +10, which the solver's own threads inherit):
  // the back end takes the cycles the front end leaves and catches up through the queue.
  // Raising one's own nice value cannot fail for lack of privilege; were it refused, only the
  // sharing of the cores would differ, never a result.
  ::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
  // The back end's parallel loops (loop-closure submaps and registration) in an arena of its
  // own with one slot: they run on this thread at its priority, not on the process's shared
  // worker threads, where they would sit between the front end's chunks at the front end's
  // priority. Their reductions are deterministic, so the results do not change.
  tbb::task_arena arena(1);
  KeyFrameInput in;
  while (queue_.Pop(&in)) {
    try {
      busy_.store(true, std::memory_order_relaxed);
      arena.execute([&] { Run(in); });
      busy_.store(false, std::memory_order_relaxed);
    } catch (...) {
      error_ = std::current_exception();
      queue_.Close(/*discard=*/true);
      return;
    }
  }
}

void BackendThread::Run(KeyFrameInput& in) {
  if (before_keyframe_) before_keyframe_(in.id);
  const auto t0 = Clock::now();
  session_.AddKeyFrame(in);
  seconds_.push_back(Seconds(t0));
  loops_.store(session_.loops());
  if (keep_) kept_.push_back(std::move(in));
}

void FinishBackEnd(GraphSession* main, RunResult* result) {
  main->Finish();
  for (const std::string& n : main->notes()) result->notes.push_back(n);
  result->keyframes = main->graph().NumKeyFrames();
  result->loops = main->loops();
  result->gnss_factors = main->gnss_factors();
  result->imu_factors = main->imu_factors();
  result->wheel_factors = main->wheel_factors();
  result->odometry_factors = main->odometry_factors();
  result->solves = main->solves();
  result->consistency = main->consistency();
  result->calibration = main->calibration();
  result->backend_time_s = main->time_s();
}

std::vector<double> BackendSecondsPerScan(size_t scans, const std::vector<size_t>& keyframe_scan,
                                          const std::vector<double>& keyframe_s) {
  std::vector<double> out(scans, 0.0);
  for (size_t k = 0; k < keyframe_s.size(); ++k) out[keyframe_scan[k]] = keyframe_s[k];
  return out;
}

}  // namespace fusemap::pipeline
