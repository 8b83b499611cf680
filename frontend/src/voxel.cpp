#include "fusemap/frontend/voxel.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <string>
#include <utility>

#include "fusemap/core/error.h"

namespace fusemap::frontend {

void KeyIndex::Reset(size_t capacity) {
  keys_.assign(capacity, kEmpty);
  values_.assign(capacity, 0);
  mask_ = capacity - 1;
  size_ = 0;
}

void KeyIndex::Set(uint64_t key, uint32_t value) {
  if (2 * (size_ + 1) > keys_.size()) {  // keep at most half full: short probes
    std::vector<uint64_t> keys;
    std::vector<uint32_t> values;
    keys.swap(keys_);
    values.swap(values_);
    Reset(2 * keys.size());
    for (size_t i = 0; i < keys.size(); ++i) {
      if (keys[i] != kEmpty) Set(keys[i], values[i]);
    }
  }
  size_t i = VoxelHash{}(key)&mask_;
  while (keys_[i] != kEmpty && keys_[i] != key) i = (i + 1) & mask_;
  if (keys_[i] == kEmpty) {
    keys_[i] = key;
    ++size_;
  }
  values_[i] = value;
}

void KeyIndex::Erase(uint64_t key) {
  size_t i = VoxelHash{}(key)&mask_;
  while (keys_[i] != key) {
    if (keys_[i] == kEmpty) return;
    i = (i + 1) & mask_;
  }
  // Backward shift: later keys of the same probe run move into the hole when their home slot
  // does not lie cyclically within (hole, their slot], so every key stays reachable.
  for (size_t j = (i + 1) & mask_; keys_[j] != kEmpty; j = (j + 1) & mask_) {
    const size_t home = VoxelHash{}(keys_[j]) & mask_;
    const bool stays = i <= j ? (i < home && home <= j) : (i < home || home <= j);
    if (stays) continue;
    keys_[i] = keys_[j];
    values_[i] = values_[j];
    i = j;
  }
  keys_[i] = kEmpty;
  --size_;
}

namespace {

// The one voxel pass over points of either format (PositionOf reads them as doubles).
template <class Point>
std::vector<uint32_t> FirstPerVoxel(const std::vector<Point>& points, double voxel_size) {
  if (!(voxel_size > 0.0)) {
    throw ConfigError("voxel_size", "must be > 0, got " + std::to_string(voxel_size));
  }
  const double inv = 1.0 / voxel_size;
  // Fixed chunks (independent of the thread count): each finds its first point per voxel in
  // parallel; the merge in chunk order keeps the globally first one, so the result is the same
  // as a serial pass, in ascending index order.
  const size_t n = points.size();
  const size_t chunks = std::min<size_t>(kVoxelChunks, std::max<size_t>(1, n / 4096));
  std::vector<std::vector<std::pair<uint64_t, uint32_t>>> firsts(chunks);
  tbb::parallel_for(size_t{0}, chunks, [&](size_t c) {
    const size_t lo = n * c / chunks, hi = n * (c + 1) / chunks;
    FlatKeyIndex set(hi - lo + 16);
    bool inserted = false;
    auto& out = firsts[c];
    out.reserve((hi - lo) / 4 + 16);
    for (size_t i = lo; i < hi; ++i) {
      const uint64_t key = VoxelKeyOf(PositionOf(points[i]), inv);
      set.FindOrInsert(key, &inserted);
      if (inserted) out.emplace_back(key, static_cast<uint32_t>(i));
    }
  });
  size_t total = 0;
  for (const auto& f : firsts) total += f.size();
  FlatKeyIndex set(total + 16);
  std::vector<uint32_t> out;
  out.reserve(total);
  bool inserted = false;
  for (const auto& f : firsts) {
    for (const auto& [key, idx] : f) {
      set.FindOrInsert(key, &inserted);
      if (inserted) out.push_back(idx);
    }
  }
  return out;
}

}  // namespace

std::vector<uint32_t> VoxelDownsampleIndices(const std::vector<Eigen::Vector3d>& points,
                                             double voxel_size) {
  return FirstPerVoxel(points, voxel_size);
}

std::vector<uint32_t> VoxelDownsampleIndices(const CloudPoints& points, double voxel_size) {
  return FirstPerVoxel(points, voxel_size);
}

std::vector<Eigen::Vector3d> VoxelDownsample(const std::vector<Eigen::Vector3d>& points,
                                             double voxel_size) {
  const std::vector<uint32_t> idx = VoxelDownsampleIndices(points, voxel_size);
  std::vector<Eigen::Vector3d> out;
  out.reserve(idx.size());
  for (uint32_t i : idx) out.push_back(points[i]);
  return out;
}

std::vector<Eigen::Vector3d> VoxelDownsample(const CloudPoints& points, double voxel_size) {
  const std::vector<uint32_t> idx = VoxelDownsampleIndices(points, voxel_size);
  std::vector<Eigen::Vector3d> out;
  out.reserve(idx.size());
  for (uint32_t i : idx) out.push_back(points[i].xyz());
  return out;
}

}  // namespace fusemap::frontend
