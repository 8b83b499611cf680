#include <cmath>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/io/tiled_map.h"
#include "voxel_centroids.h"

namespace fusemap {

std::vector<LidarPoint> BuildVoxelMap(const MapClouds& clouds, double voxel_m) {
  if (!(voxel_m > 0.0) || !std::isfinite(voxel_m)) {
    throw ConfigError("map.voxel_m", "must be > 0, got " + std::to_string(voxel_m));
  }
  if (clouds.T_w_l.size() != clouds.count) {
    throw Error("BuildVoxelMap: " + std::to_string(clouds.count) + " clouds but " +
                std::to_string(clouds.T_w_l.size()) + " poses");
  }
  if (clouds.count > 0 && !clouds.load) throw Error("BuildVoxelMap: no cloud loader");
  io_detail::VoxelCentroids map(voxel_m);
  for (size_t k = 0; k < clouds.count; ++k) {
    const Eigen::Matrix3d R = clouds.T_w_l[k].R();
    const Eigen::Vector3d t = clouds.T_w_l[k].p;
    const SharedCloud cloud = io_detail::LoadCloud(clouds, k);
    for (const CloudPoint& p : *cloud) {
      const Eigen::Vector3d q = R * Eigen::Vector3d(p.x, p.y, p.z) + t;
      if (q.allFinite()) map.Add(q, p.intensity);
    }
  }
  std::vector<LidarPoint> out;
  out.reserve(map.size());
  map.AppendTo(&out);
  return out;
}

}  // namespace fusemap
