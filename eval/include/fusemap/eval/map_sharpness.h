// Map sharpness without ground truth: the same scans placed by two trajectories give a crisper
// map from the better one. Every voxel with enough points contributes its plane thickness (the
// square root of the smallest eigenvalue of its point covariance); the figure is their mean.
// Walls and floors seen from several poses stay thin only when the poses agree.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <vector>

#include "fusemap/core/se3.h"

namespace fusemap::eval {

struct MapSharpnessOptions {
  double voxel_size = 0.5;  ///< [m]
  int min_points = 10;      ///< voxels with fewer points are not counted
};

struct MapSharpness {
  double mean_thickness = 0.0;    ///< [m], over the counted voxels
  double median_thickness = 0.0;  ///< [m]
  size_t voxels = 0;              ///< counted voxels
  size_t points = 0;              ///< points placed
};

/// The same measure, one cloud at a time: Add places points (world frame) in order, Result
/// measures. Adding the clouds of ComputeMapSharpness point by point in its order, each placed as
/// R * p_s + p with R = T_w_s.R(), gives the same figures, bit for bit. Throws as
/// ComputeMapSharpness for out-of-range options.
class MapSharpnessAccumulator {
 public:
  explicit MapSharpnessAccumulator(const MapSharpnessOptions& options = {});
  ~MapSharpnessAccumulator();
  MapSharpnessAccumulator(const MapSharpnessAccumulator&) = delete;
  MapSharpnessAccumulator& operator=(const MapSharpnessAccumulator&) = delete;

  void Add(const Eigen::Vector3d& p_w);  ///< non-finite points are skipped
  MapSharpness Result() const;

 private:
  struct Voxels;
  MapSharpnessOptions options_;
  double inv_ = 0.0;
  size_t points_ = 0;
  std::unique_ptr<Voxels> voxels_;
};

/// Places clouds[i] (sensor frame) at T_w_s[i] and measures the map's plane thickness. Throws
/// Error when the sizes differ or the options are out of range; no counted voxel gives zeros.
MapSharpness ComputeMapSharpness(const std::vector<std::vector<Eigen::Vector3d>>& clouds,
                                 const std::vector<SE3>& T_w_s,
                                 const MapSharpnessOptions& options = {});

}  // namespace fusemap::eval
