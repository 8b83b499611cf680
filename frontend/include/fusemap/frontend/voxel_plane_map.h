// A voxelized map whose voxels hold running point moments; planar voxels become point-to-plane
// targets, found by a kd-tree (nanoflann) over their means.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <utility>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/frontend/voxel.h"

namespace fusemap::frontend {

/// First and second moments of a voxel's points, about the voxel's lower corner (keeps the
/// sums small far from the origin).
struct VoxelMoments {
  int n = 0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
};

/// The moments a point set adds to a map; kept so that the same set can be removed exactly.
struct VoxelContribution {
  std::vector<std::pair<uint64_t, VoxelMoments>> cells;
};

/// A planar voxel: the plane through `mean` with unit `normal`; `thickness` = sqrt(smallest
/// eigenvalue of the point covariance) [m].
struct PlaneTarget {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double thickness = 0.0;
  int n = 0;
};

struct VoxelPlaneMapOptions {
  double voxel_size = 1.0;    ///< [m]
  int min_points = 5;         ///< points a voxel needs before it is fitted
  double max_flatness = 0.1;  ///< largest accepted lambda_min / lambda_mid (0 = perfect plane)
};

class VoxelPlaneMap {
 public:
  explicit VoxelPlaneMap(const VoxelPlaneMapOptions& options = {});
  ~VoxelPlaneMap();
  VoxelPlaneMap(VoxelPlaneMap&&) noexcept;
  VoxelPlaneMap& operator=(VoxelPlaneMap&&) noexcept;

  const VoxelPlaneMapOptions& options() const { return options_; }

  /// The moments of points (map frame) per voxel. Thread-safe, does not modify the map.
  VoxelContribution Accumulate(const std::vector<Eigen::Vector3d>& points) const;
  /// The same for points in another frame, moved into the map frame by T_w_p point by point
  /// (no map-frame copy of the cloud is made); the sums are the same bits as for the moved cloud.
  VoxelContribution Accumulate(const std::vector<Eigen::Vector3d>& points, const SE3& T_w_p) const;
  void Add(const VoxelContribution& c);
  /// The moments of `fine` (a contribution to a map of voxel_size `fine_size`) summed into
  /// voxels `factor` times as large: each coarse voxel is the union of factor^3 fine ones (for a
  /// power-of-two factor, the voxels a direct Accumulate at factor * fine_size gives). One pass
  /// over the points then feeds a map at each of two resolutions.
  static VoxelContribution Coarsen(const VoxelContribution& fine, double fine_size, int factor);
  /// Subtracts a contribution previously added (voxels left empty are dropped).
  void Remove(const VoxelContribution& c);
  /// Re-fits the planes of the voxels changed since the last call and rebuilds the search index.
  /// Queries see the state of the last Update().
  void Update();
  /// Convenience: Accumulate + Add + Update.
  void Insert(const std::vector<Eigen::Vector3d>& points);

  size_t NumVoxels() const { return voxels_.size(); }
  size_t NumPlanes() const { return targets_.size(); }
  bool Empty() const { return targets_.empty(); }
  const std::vector<PlaneTarget>& targets() const { return targets_; }

  /// Index of the plane target whose mean is nearest to p, or -1 when none is within
  /// sqrt(max_dist_sq). dist_sq receives the squared distance to that mean.
  int Nearest(const Eigen::Vector3d& p, double max_dist_sq, double* dist_sq) const;
  /// The (up to) k <= kMaxNearest plane targets whose means are nearest to p within
  /// sqrt(max_dist_sq), nearest first: returns how many were found; idx[j] and dist_sq[j] hold
  /// them (arrays of k). The first is the one Nearest() finds.
  static constexpr int kMaxNearest = 16;
  int NearestK(const Eigen::Vector3d& p, double max_dist_sq, int k, int* idx,
               double* dist_sq) const;

 private:
  /// Accumulate of the points moved by *T_w_p, or as they are when T_w_p is null.
  VoxelContribution AccumulateMoved(const std::vector<Eigen::Vector3d>& points,
                                    const SE3* T_w_p) const;
  struct Voxel {
    VoxelMoments m;
    bool dirty = true;
    bool planar = false;
    PlaneTarget plane;
  };
  struct Index;

  VoxelPlaneMapOptions options_;
  // The voxels in one dense array (an empty voxel's slot takes the last one) and their keys'
  // slots: a map that lives for a whole drive, its voxels coming and going with the key frames,
  // stays contiguous instead of scattering one heap node per voxel.
  std::vector<std::pair<uint64_t, Voxel>> voxels_;
  KeyIndex slots_;
  std::vector<PlaneTarget> targets_;
  std::unique_ptr<Index> index_;
};

}  // namespace fusemap::frontend
