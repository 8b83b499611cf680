// The map of a long drive as square tiles of the world x-y plane: DIR/map_tiles/tile_<ix>_<iy>.pcd
// (binary PCD, one centroid per voxel within the tile), an index DIR/map_tiles/tiles.csv, and one
// coarser overview DIR/map.pcd. Built tile by tile from key-frame clouds loaded on demand, so
// memory follows the densest tile, not the drive. BuildVoxelMap is the same assembly as one
// map in memory (map.pcd of an untiled run).
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "fusemap/core/cloud_point.h"
#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"

namespace fusemap {

struct TiledMapOptions {
  double tile_size_m = 100.0;     ///< tile edge; tile (ix, iy) covers [ix, ix + 1) * size in x
  double tile_voxel_m = 0.2;      ///< voxel of the tiles [m]
  double overview_voxel_m = 1.0;  ///< voxel of the overview; tile_size_m must be a multiple of it
  std::string tiles_folder = "map_tiles";  ///< under the output folder
  std::string overview_file = "map.pcd";   ///< under the output folder; empty: none
  /// Tiles built at once, each on a thread of its own; above 1, MapClouds::load must be safe to
  /// call from several threads. The files are the same bytes whatever the count.
  int threads = 1;
};

/// The key-frame clouds: cloud k (lidar frame) is placed in the world by T_w_l[k].
struct MapClouds {
  size_t count = 0;
  /// Cloud k's records, shared and read in place (e.g. the cloud store's own, not a copy); the
  /// writers hold each only while they read it.
  std::function<SharedCloud(size_t k)> load;
  std::vector<SE3> T_w_l;
  /// Bounds of each cloud in its lidar frame (KeyFrameCloudStore::Bounds): tiles are assigned
  /// without loading. Empty: every cloud is loaded once more to find them.
  std::vector<Eigen::AlignedBox3f> bounds_l;
};

/// One line of tiles.csv.
struct MapTile {
  int ix = 0;
  int iy = 0;
  double min_x = 0.0;
  double min_y = 0.0;
  double size = 0.0;
  size_t points = 0;
  std::string file;  ///< relative to the tiles folder
};

struct TiledMapSummary {
  std::vector<MapTile> tiles;  ///< tiles with points, in (iy, ix) order
  size_t tile_points = 0;      ///< over all tiles
  size_t overview_points = 0;
  size_t cloud_loads = 0;             ///< calls of MapClouds::load (a cloud on k tiles: k loads)
  size_t peak_tile_input_points = 0;  ///< most points gathered for one tile
};

/// The tile index of world x (or y): floor(x / tile_size) computed through the overview voxel
/// index, so a tile holds whole overview voxels.
int TileIndex(double x, const TiledMapOptions& options);

/// Writes the tiles, tiles.csv (`ix,iy,min_x,min_y,size,points,file`) and the overview into
/// out_dir (created when absent; earlier tile_*.pcd there are removed). Non-finite points are
/// skipped; deterministic. Throws ConfigError for a non-positive size or voxel or a tile size that
/// is not a multiple of the overview voxel, Error when the counts differ, InputError when a file
/// cannot be written.
TiledMapSummary WriteTiledMap(const std::string& out_dir, const MapClouds& clouds,
                              const TiledMapOptions& options = {});

/// The whole map at `voxel_m`: every cloud loaded once, in order, placed by T_w_l, one centroid
/// (mean intensity) per occupied voxel in first-seen order; non-finite points are skipped. The
/// accumulation is that of the tiles, so a map within one tile equals that tile. Throws
/// ConfigError for a non-positive voxel and Error when the counts differ.
std::vector<LidarPoint> BuildVoxelMap(const MapClouds& clouds, double voxel_m);

}  // namespace fusemap
