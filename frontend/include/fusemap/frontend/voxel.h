// Voxel keys and voxel downsampling of point sets.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

#include "fusemap/frontend/cloud_points.h"

namespace fusemap::frontend {

/// Integer voxel coordinates packed into 64 bits (21 bits each, two's complement): +-1e6 voxels
/// per axis, i.e. +-100 km at 0.1 m.
inline uint64_t PackVoxel(int64_t ix, int64_t iy, int64_t iz) {
  constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
  return ((static_cast<uint64_t>(ix) & kMask) << 42) | ((static_cast<uint64_t>(iy) & kMask) << 21) |
         (static_cast<uint64_t>(iz) & kMask);
}

inline Eigen::Vector3i VoxelCoords(const Eigen::Vector3d& p, double inv_size) {
  return {static_cast<int>(std::floor(p.x() * inv_size)),
          static_cast<int>(std::floor(p.y() * inv_size)),
          static_cast<int>(std::floor(p.z() * inv_size))};
}

inline uint64_t VoxelKeyOf(const Eigen::Vector3d& p, double inv_size) {
  const Eigen::Vector3i c = VoxelCoords(p, inv_size);
  return PackVoxel(c.x(), c.y(), c.z());
}

/// Inverse of PackVoxel (sign-extends the 21-bit fields).
inline Eigen::Vector3i UnpackVoxel(uint64_t key) {
  auto field = [](uint64_t v) {
    const int64_t x = static_cast<int64_t>(v & ((uint64_t{1} << 21) - 1));
    return static_cast<int>(x >= (int64_t{1} << 20) ? x - (int64_t{1} << 21) : x);
  };
  return {field(key >> 42), field(key >> 21), field(key)};
}

/// Mixes a packed key for hash tables (keys of neighbouring voxels differ in few bits).
struct VoxelHash {
  size_t operator()(uint64_t k) const {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    return static_cast<size_t>(k);
  }
};

/// Open-addressing map from voxel key to a dense slot number 0, 1, 2, ... (linear probing,
/// power-of-two capacity, never rehashes: sized for `max_keys` distinct keys).
class FlatKeyIndex {
 public:
  explicit FlatKeyIndex(size_t max_keys) {
    size_t cap = 16;
    while (cap < 2 * max_keys) cap <<= 1;
    keys_.assign(cap, kEmpty);
    slots_.assign(cap, 0);
    mask_ = cap - 1;
  }
  /// The slot of key; a new key gets slot `size()` and `inserted` is set.
  uint32_t FindOrInsert(uint64_t key, bool* inserted) {
    size_t i = VoxelHash{}(key)&mask_;
    while (true) {
      if (keys_[i] == kEmpty) {
        keys_[i] = key;
        slots_[i] = size_++;
        *inserted = true;
        return slots_[i];
      }
      if (keys_[i] == key) {
        *inserted = false;
        return slots_[i];
      }
      i = (i + 1) & mask_;
    }
  }
  uint32_t size() const { return size_; }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};  // packed keys use only the low 63 bits
  std::vector<uint64_t> keys_;
  std::vector<uint32_t> slots_;
  size_t mask_ = 0;
  uint32_t size_ = 0;
};

/// Open-addressing map from voxel key to a 32-bit value that grows and erases (linear probing,
/// power-of-two capacity at most half full, erase by backward shift: no tombstones, so probe
/// lengths do not creep up as keys come and go over a long drive). Two flat arrays: no
/// allocation per key, unlike a node-based hash map whose nodes scatter through the heap.
class KeyIndex {
 public:
  static constexpr uint32_t kNone = ~uint32_t{0};
  KeyIndex() { Reset(16); }
  /// The value of key, or kNone.
  uint32_t Find(uint64_t key) const {
    for (size_t i = VoxelHash{}(key)&mask_;; i = (i + 1) & mask_) {
      if (keys_[i] == key) return values_[i];
      if (keys_[i] == kEmpty) return kNone;
    }
  }
  /// Inserts key with value, or overwrites its value.
  void Set(uint64_t key, uint32_t value);
  /// Removes key (no-op when absent).
  void Erase(uint64_t key);
  size_t size() const { return size_; }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};  // packed keys use only the low 63 bits
  void Reset(size_t capacity);
  std::vector<uint64_t> keys_;
  std::vector<uint32_t> values_;
  size_t mask_ = 0;
  size_t size_ = 0;
};

/// Voxel passes split their input into at most this many fixed chunks (parallel, then merged in
/// order), so results do not depend on the number of threads.
inline constexpr size_t kVoxelChunks = 16;

/// Indices of one point per occupied voxel (the first in input order), in input order.
/// Deterministic. voxel_size must be > 0 (ConfigError otherwise).
std::vector<uint32_t> VoxelDownsampleIndices(const std::vector<Eigen::Vector3d>& points,
                                             double voxel_size);

/// The same over a stored cloud's records (the same indices as over their Vector3d copy).
std::vector<uint32_t> VoxelDownsampleIndices(const CloudPoints& points, double voxel_size);

/// One point per occupied voxel (the first in input order).
std::vector<Eigen::Vector3d> VoxelDownsample(const std::vector<Eigen::Vector3d>& points,
                                             double voxel_size);
/// The same over a stored cloud's records, read in place: the kept points as Vector3d.
std::vector<Eigen::Vector3d> VoxelDownsample(const CloudPoints& points, double voxel_size);

}  // namespace fusemap::frontend
