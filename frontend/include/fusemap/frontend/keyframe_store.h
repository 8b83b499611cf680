// Key-frame clouds of a long drive with bounded memory: each cloud (lidar frame) is kept in
// memory, optionally voxel-downsampled, until the resident clouds exceed a byte budget; the least
// recently used ones then go to a scratch folder (one binary file per key frame) and are read back
// on demand. Loop verification and the map ask for clouds by key-frame id.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <list>
#include <string>
#include <unordered_map>
#include <vector>

#include "fusemap/core/types.h"
#include "fusemap/frontend/cloud_points.h"

namespace fusemap::frontend {

struct KeyFrameStoreOptions {
  /// Voxel downsampling applied by Put (one point per voxel, the first) [m]; 0 keeps the cloud.
  double voxel = 0.0;
  /// Resident clouds stay within this many bytes (16 per point) when a scratch folder is set.
  size_t memory_budget_bytes = size_t{256} << 20;
  /// Where clouds beyond the budget are written; empty: every cloud stays in memory.
  std::string scratch_dir;
  /// Delete the files this store wrote when it is destroyed.
  bool remove_files = true;
};

/// What the store holds and has done.
struct KeyFrameStoreStats {
  size_t frames = 0;
  size_t points = 0;  ///< over all frames
  size_t resident_frames = 0;
  size_t resident_bytes = 0;
  size_t peak_resident_bytes = 0;
  size_t spilled_frames = 0;  ///< frames that have a file
  size_t bytes_written = 0;
  size_t loads = 0;  ///< clouds read back from the scratch folder
};

/// Scratch file layout (little-endian): "FMKC", uint32 version 1, uint64 point count, then one
/// float32 x y z intensity record per point (CloudPoint, as the store keeps them in memory). The
/// store keeps x, y, z and intensity only (dt_s and ring read back as 0), so a cloud reads the
/// same from memory and from disk. Not thread-safe; a SharedCloud it handed out stays valid
/// and unchanged whatever the store does afterwards.
class KeyFrameCloudStore {
 public:
  /// Creates the scratch folder when set; throws InputError naming it when it cannot be created
  /// or written, ConfigError for a negative voxel.
  explicit KeyFrameCloudStore(const KeyFrameStoreOptions& options = {});
  ~KeyFrameCloudStore();
  KeyFrameCloudStore(const KeyFrameCloudStore&) = delete;
  KeyFrameCloudStore& operator=(const KeyFrameCloudStore&) = delete;

  /// Stores the cloud of key frame `id` (any id not stored yet, Error otherwise); may write the
  /// least recently used clouds to the scratch folder (InputError when that fails).
  void Put(int id, const std::vector<LidarPoint>& points_l);
  /// The same for a cloud already in the store's layout: kept as it is (moved, not converted;
  /// with options.voxel > 0 downsampled in place first).
  void Put(int id, CloudPoints&& points_l);

  /// The cloud of `id` as stored, shared rather than copied (Error when unknown); read back
  /// from its file when it is not resident (InputError naming the file when it is missing,
  /// truncated or not a store file). The store may evict its own reference later; the holder's
  /// keeps the records.
  SharedCloud Points(int id);
  /// Copies of the cloud of `id` as LidarPoints (dt_s, ring 0) and as Eigen vectors.
  std::vector<LidarPoint> Get(int id);
  std::vector<Eigen::Vector3d> GetXyz(int id);

  /// Axis-aligned bounds of the stored cloud of `id` in its lidar frame (empty box for no points).
  const Eigen::AlignedBox3f& Bounds(int id) const;
  size_t NumPoints(int id) const;
  bool Contains(int id) const { return frames_.count(id) != 0; }
  size_t size() const { return frames_.size(); }
  /// Ids in ascending order.
  std::vector<int> Ids() const;

  const KeyFrameStoreStats& stats() const { return stats_; }
  const KeyFrameStoreOptions& options() const { return options_; }
  /// The scratch file of `id` (whether or not it was written yet).
  std::string FilePath(int id) const;

 private:
  struct Frame {
    SharedCloud records;  ///< resident records, null when only on disk
    bool resident = false;
    bool on_disk = false;
    size_t points = 0;
    Eigen::AlignedBox3f bounds;
    std::list<int>::iterator lru;  ///< position in lru_ when resident
  };
  Frame& At(int id);
  const Frame& At(int id) const;
  void Touch(int id, Frame& f);
  void MakeResident(int id, Frame& f, CloudPoints points);
  void Enforce(int keep_id);
  void Spill(int id, Frame& f);
  CloudPoints ReadFile(int id) const;

  KeyFrameStoreOptions options_;
  std::unordered_map<int, Frame> frames_;
  std::list<int> lru_;  ///< resident ids, most recently used first
  KeyFrameStoreStats stats_;
  bool created_dir_ = false;
};

}  // namespace fusemap::frontend
