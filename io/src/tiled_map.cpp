#include "fusemap/io/tiled_map.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <utility>

#include "fusemap/core/error.h"
#include "fusemap/io/pcd.h"
#include "voxel_centroids.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

void RequirePositive(const char* field, double v) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    throw ConfigError(field, "must be > 0, got " + std::to_string(v));
  }
}

int64_t FloorDiv(int64_t a, int64_t b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0))); }

int64_t OverviewPerTile(const TiledMapOptions& o) {
  return static_cast<int64_t>(std::llround(o.tile_size_m / o.overview_voxel_m));
}

int TileOf(double x, double inv_overview, int64_t per_tile) {
  return static_cast<int>(FloorDiv(static_cast<int64_t>(std::floor(x * inv_overview)), per_tile));
}

void Validate(const TiledMapOptions& o) {
  RequirePositive("tile_size_m", o.tile_size_m);
  RequirePositive("tile_voxel_m", o.tile_voxel_m);
  RequirePositive("overview_voxel_m", o.overview_voxel_m);
  const double ratio = o.tile_size_m / o.overview_voxel_m;
  if (ratio < 0.5 || std::abs(ratio - std::round(ratio)) > 1e-6 * ratio) {
    throw ConfigError("tile_size_m", "must be a whole multiple of overview_voxel_m (" +
                                         std::to_string(o.overview_voxel_m) + "), got " +
                                         std::to_string(o.tile_size_m));
  }
  if (o.tiles_folder.empty()) throw ConfigError("tiles_folder", "must not be empty");
  if (o.threads < 1) throw ConfigError("threads", "must be >= 1, got " + std::to_string(o.threads));
}

using Buckets = std::map<std::pair<int, int>, std::vector<size_t>>;

// One tile as built (on whichever thread): its index line, its overview points until the
// overview is put together in tile order, and its counts.
struct BuiltTile {
  MapTile tile;
  std::vector<LidarPoint> overview;
  size_t gathered = 0;
  size_t loads = 0;
  std::exception_ptr error;
};

void CheckClouds(const MapClouds& clouds) {
  if (clouds.T_w_l.size() != clouds.count ||
      (!clouds.bounds_l.empty() && clouds.bounds_l.size() != clouds.count)) {
    throw Error("WriteTiledMap: " + std::to_string(clouds.count) + " clouds, " +
                std::to_string(clouds.T_w_l.size()) + " poses and " +
                std::to_string(clouds.bounds_l.size()) + " bounds");
  }
  if (clouds.count > 0 && !clouds.load) throw Error("WriteTiledMap: no cloud loader");
}

// Creates the tiles folder and removes the tile files of an earlier map in it.
fs::path PrepareTilesFolder(const std::string& out_dir, const TiledMapOptions& options) {
  fs::path tiles_dir = fs::path(out_dir) / options.tiles_folder;
  std::error_code ec;
  fs::create_directories(tiles_dir, ec);
  if (ec || !fs::is_directory(tiles_dir)) {
    throw InputError(tiles_dir.string(), 0,
                     "cannot create the map tiles folder" + (ec ? ": " + ec.message() : ""));
  }
  for (const auto& entry : fs::directory_iterator(tiles_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("tile_", 0) == 0 && entry.path().extension() == ".pcd") {
      fs::remove(entry.path(), ec);
    }
  }
  return tiles_dir;
}

// The clouds whose world bounds touch each tile, ordered by (iy, ix). Clouds without bounds are
// loaded once to find them (counted in *loads).
Buckets BucketClouds(const MapClouds& clouds, const TiledMapOptions& options, size_t* loads) {
  const double inv_ov = 1.0 / options.overview_voxel_m;
  const int64_t per_tile = OverviewPerTile(options);
  Buckets buckets;
  for (size_t k = 0; k < clouds.count; ++k) {
    Eigen::AlignedBox3f box;
    if (!clouds.bounds_l.empty()) {
      box = clouds.bounds_l[k];
    } else {
      ++*loads;
      const SharedCloud cloud = io_detail::LoadCloud(clouds, k);
      for (const CloudPoint& p : *cloud) {
        const Eigen::Vector3f v(p.x, p.y, p.z);
        if (v.allFinite()) box.extend(v);
      }
    }
    if (box.isEmpty()) continue;
    Eigen::AlignedBox3d world;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3f corner = box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(c));
      world.extend(clouds.T_w_l[k] * corner.cast<double>());
    }
    if (!world.min().allFinite() || !world.max().allFinite()) continue;
    constexpr double kMargin = 1e-3;  // float points vs the box's corners
    const int x0 = TileOf(world.min().x() - kMargin, inv_ov, per_tile);
    const int x1 = TileOf(world.max().x() + kMargin, inv_ov, per_tile);
    const int y0 = TileOf(world.min().y() - kMargin, inv_ov, per_tile);
    const int y1 = TileOf(world.max().y() + kMargin, inv_ov, per_tile);
    for (int iy = y0; iy <= y1; ++iy) {
      for (int ix = x0; ix <= x1; ++ix) buckets[{iy, ix}].push_back(k);
    }
  }
  return buckets;
}

// Gathers the points of tile (ix, iy) from its clouds and writes the tile's PCD.
void BuildTile(int ix, int iy, const std::vector<size_t>& cloud_ids, const MapClouds& clouds,
               const TiledMapOptions& options, const fs::path& tiles_dir, BuiltTile* out) {
  const double inv_ov = 1.0 / options.overview_voxel_m;
  const int64_t per_tile = OverviewPerTile(options);
  io_detail::VoxelCentroids tile(options.tile_voxel_m), coarse(options.overview_voxel_m);
  for (size_t k : cloud_ids) {
    ++out->loads;
    const Eigen::Matrix3d R = clouds.T_w_l[k].R();
    const Eigen::Vector3d t = clouds.T_w_l[k].p;
    const SharedCloud cloud = io_detail::LoadCloud(clouds, k);
    for (const CloudPoint& p : *cloud) {
      const Eigen::Vector3d q = R * Eigen::Vector3d(p.x, p.y, p.z) + t;
      if (!q.allFinite()) continue;
      if (TileOf(q.x(), inv_ov, per_tile) != ix || TileOf(q.y(), inv_ov, per_tile) != iy) continue;
      tile.Add(q, p.intensity);
      coarse.Add(q, p.intensity);
      ++out->gathered;
    }
  }
  if (tile.size() == 0) return;
  std::vector<LidarPoint> pts;
  pts.reserve(tile.size());
  tile.AppendTo(&pts);
  coarse.AppendTo(&out->overview);
  MapTile& mt = out->tile;
  mt.ix = ix;
  mt.iy = iy;
  mt.size = options.tile_size_m;
  mt.min_x = ix * options.tile_size_m;
  mt.min_y = iy * options.tile_size_m;
  mt.points = pts.size();
  mt.file = "tile_" + std::to_string(ix) + "_" + std::to_string(iy) + ".pcd";
  WritePcdBinary((tiles_dir / mt.file).string(), pts);
}

// Each tile is built and written on its own, by up to options.threads at once; an error stays
// with its tile, to be raised in tile order.
std::vector<BuiltTile> BuildTiles(const Buckets& buckets, const MapClouds& clouds,
                                  const TiledMapOptions& options, const fs::path& tiles_dir) {
  const std::vector<std::pair<std::pair<int, int>, std::vector<size_t>>> order(buckets.begin(),
                                                                               buckets.end());
  std::vector<BuiltTile> built(order.size());
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t b; (b = next.fetch_add(1)) < order.size();) {
      try {
        BuildTile(order[b].first.second, order[b].first.first, order[b].second, clouds, options,
                  tiles_dir, &built[b]);
      } catch (...) {
        built[b].error = std::current_exception();
      }
    }
  };
  std::vector<std::thread> helpers;
  for (int t = 1; t < std::min<int>(options.threads, static_cast<int>(order.size())); ++t) {
    helpers.emplace_back(work);
  }
  work();
  for (std::thread& h : helpers) h.join();
  return built;
}

// The index, the overview and the summary, put together in tile order, so the output does not
// depend on which thread built what.
void WriteIndexAndOverview(const std::string& out_dir, const fs::path& tiles_dir,
                           const TiledMapOptions& options, std::vector<BuiltTile>* built,
                           std::ofstream& index, TiledMapSummary* summary) {
  std::vector<LidarPoint> overview;
  for (BuiltTile& b : *built) {
    if (b.error) std::rethrow_exception(b.error);
    summary->cloud_loads += b.loads;
    summary->peak_tile_input_points = std::max(summary->peak_tile_input_points, b.gathered);
    if (b.tile.file.empty()) continue;
    overview.insert(overview.end(), b.overview.begin(), b.overview.end());
    std::vector<LidarPoint>().swap(b.overview);
    const MapTile& mt = b.tile;
    char line[160];
    std::snprintf(line, sizeof(line), "%d,%d,%.3f,%.3f,%.3f,%zu,", mt.ix, mt.iy, mt.min_x, mt.min_y,
                  mt.size, mt.points);
    index << line << mt.file << "\n";
    summary->tile_points += mt.points;
    summary->tiles.push_back(mt);
  }
  index.close();
  if (!index)
    throw InputError((tiles_dir / "tiles.csv").string(), 0, "writing the tile index failed");
  summary->overview_points = overview.size();
  if (!options.overview_file.empty()) {
    WritePcdBinary((fs::path(out_dir) / options.overview_file).string(), overview);
  }
}

}  // namespace

int TileIndex(double x, const TiledMapOptions& options) {
  Validate(options);
  return TileOf(x, 1.0 / options.overview_voxel_m, OverviewPerTile(options));
}

TiledMapSummary WriteTiledMap(const std::string& out_dir, const MapClouds& clouds,
                              const TiledMapOptions& options) {
  Validate(options);
  CheckClouds(clouds);
  const fs::path tiles_dir = PrepareTilesFolder(out_dir, options);
  TiledMapSummary summary;
  const Buckets buckets = BucketClouds(clouds, options, &summary.cloud_loads);
  std::ofstream index(tiles_dir / "tiles.csv");
  if (!index)
    throw InputError((tiles_dir / "tiles.csv").string(), 0, "cannot write the tile index");
  index << "ix,iy,min_x,min_y,size,points,file\n";
  std::vector<BuiltTile> built = BuildTiles(buckets, clouds, options, tiles_dir);
  WriteIndexAndOverview(out_dir, tiles_dir, options, &built, index, &summary);
  return summary;
}

}  // namespace fusemap
