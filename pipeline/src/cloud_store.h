// The key-frame clouds of one run, shared by the front end (which puts them) and the back end's
// loop closure and the outputs (which read them): a KeyFrameCloudStore behind a mutex, and the
// handle a key frame carries to its own cloud.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <mutex>
#include <utility>
#include <vector>

#include "fusemap/core/types.h"
#include "fusemap/frontend/keyframe_store.h"

namespace fusemap::pipeline {

class SharedCloudStore {
 public:
  explicit SharedCloudStore(const frontend::KeyFrameStoreOptions& options) : store_(options) {}
  SharedCloudStore(const SharedCloudStore&) = delete;
  SharedCloudStore& operator=(const SharedCloudStore&) = delete;

  void Put(int id, frontend::CloudPoints&& points_l) {
    std::lock_guard<std::mutex> lock(mutex_);
    store_.Put(id, std::move(points_l));
  }
  /// The stored records, shared: read outside the lock (they never change once stored).
  frontend::SharedCloud Points(int id) {
    std::lock_guard<std::mutex> lock(mutex_);
    return store_.Points(id);
  }
  /// Read once every cloud is in (no lock: Put has ended).
  const Eigen::AlignedBox3f& Bounds(int id) const { return store_.Bounds(id); }
  const frontend::KeyFrameStoreStats& stats() const { return store_.stats(); }

 private:
  frontend::KeyFrameCloudStore store_;
  std::mutex mutex_;  // the front end puts clouds while the back end's loop closure reads
};

/// A key frame's cloud in the run's store: its points (lidar frame, deskewed, downsampled).
struct CloudHandle {
  SharedCloudStore* store = nullptr;
  int id = -1;
  explicit operator bool() const { return store != nullptr; }
  frontend::SharedCloud Points() const { return store->Points(id); }
};

}  // namespace fusemap::pipeline
