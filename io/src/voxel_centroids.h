// Voxel centroids in first-seen order: the one accumulator of fusemap's maps (the tiles, the
// overview and the single map.pcd of io/tiled_map.h), and the checked load of a cloud they read.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "fusemap/core/error.h"
#include "fusemap/core/types.h"
#include "fusemap/io/tiled_map.h"

namespace fusemap::io_detail {

/// Cloud k of `clouds`, shared: held by the caller while it reads the records (Error when the
/// loader gives none).
inline SharedCloud LoadCloud(const MapClouds& clouds, size_t k) {
  SharedCloud cloud = clouds.load(k);
  if (!cloud)
    throw Error("map writer: the loader gave no cloud for key frame " + std::to_string(k));
  return cloud;
}

class VoxelCentroids {
 public:
  explicit VoxelCentroids(double voxel) : inv_(1.0 / voxel) {}
  void Add(const Eigen::Vector3d& q, float intensity) {
    const uint64_t key = Pack(static_cast<int64_t>(std::floor(q.x() * inv_)),
                              static_cast<int64_t>(std::floor(q.y() * inv_)),
                              static_cast<int64_t>(std::floor(q.z() * inv_)));
    auto [it, inserted] = slot_.try_emplace(key, cells_.size());
    if (inserted) cells_.emplace_back();
    Cell& c = cells_[it->second];
    c.sum += q;
    c.intensity += std::isfinite(intensity) ? intensity : 0.0;
    ++c.n;
  }
  void AppendTo(std::vector<LidarPoint>* out) const {
    for (const Cell& c : cells_) {
      const Eigen::Vector3d m = c.sum / c.n;
      LidarPoint p;
      p.x = static_cast<float>(m.x());
      p.y = static_cast<float>(m.y());
      p.z = static_cast<float>(m.z());
      p.intensity = static_cast<float>(c.intensity / c.n);
      out->push_back(p);
    }
  }
  size_t size() const { return cells_.size(); }

 private:
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double intensity = 0.0;
    int n = 0;
  };
  struct Hash {
    size_t operator()(uint64_t k) const {
      k ^= k >> 33;
      k *= 0xff51afd7ed558ccdULL;
      k ^= k >> 33;
      return static_cast<size_t>(k);
    }
  };
  // 21 bits per axis: unique as long as the points span fewer than 2^21 voxels per axis (one
  // tile, or a whole map of +-100 km at 0.1 m).
  static uint64_t Pack(int64_t ix, int64_t iy, int64_t iz) {
    constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
    return ((static_cast<uint64_t>(ix) & kMask) << 42) |
           ((static_cast<uint64_t>(iy) & kMask) << 21) | (static_cast<uint64_t>(iz) & kMask);
  }
  double inv_;
  std::unordered_map<uint64_t, size_t, Hash> slot_;
  std::vector<Cell> cells_;
};

}  // namespace fusemap::io_detail
