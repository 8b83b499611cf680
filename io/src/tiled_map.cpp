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
#include <unordered_map>
#include <utility>

#include "fusemap/core/error.h"
#include "fusemap/io/pcd.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

// Voxel centroids in first-seen order.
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
  // 21 bits per axis: unique within one tile as long as it spans fewer than 2^21 voxels.
  static uint64_t Pack(int64_t ix, int64_t iy, int64_t iz) {
    constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
    return ((static_cast<uint64_t>(ix) & kMask) << 42) |
           ((static_cast<uint64_t>(iy) & kMask) << 21) | (static_cast<uint64_t>(iz) & kMask);
  }
  double inv_;
  std::unordered_map<uint64_t, size_t, Hash> slot_;
  std::vector<Cell> cells_;
};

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

}  // namespace

int TileIndex(double x, const TiledMapOptions& options) {
  Validate(options);
  return TileOf(x, 1.0 / options.overview_voxel_m, OverviewPerTile(options));
}

TiledMapSummary WriteTiledMap(const std::string& out_dir, const MapClouds& clouds,
                              const TiledMapOptions& options) {
  Validate(options);
  if (clouds.T_w_l.size() != clouds.count ||
      (!clouds.bounds_l.empty() && clouds.bounds_l.size() != clouds.count)) {
    throw Error("WriteTiledMap: " + std::to_string(clouds.count) + " clouds, " +
                std::to_string(clouds.T_w_l.size()) + " poses and " +
                std::to_string(clouds.bounds_l.size()) + " bounds");
  }
  if (clouds.count > 0 && !clouds.load) throw Error("WriteTiledMap: no cloud loader");
  const fs::path tiles_dir = fs::path(out_dir) / options.tiles_folder;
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

  const double inv_ov = 1.0 / options.overview_voxel_m;
  const int64_t per_tile = OverviewPerTile(options);
  TiledMapSummary summary;

  // Buckets: the clouds whose world bounds touch each tile, ordered by (iy, ix).
  std::map<std::pair<int, int>, std::vector<size_t>> buckets;
  for (size_t k = 0; k < clouds.count; ++k) {
    Eigen::AlignedBox3f box;
    if (!clouds.bounds_l.empty()) {
      box = clouds.bounds_l[k];
    } else {
      ++summary.cloud_loads;
      for (const LidarPoint& p : clouds.load(k)) {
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

  std::ofstream index(tiles_dir / "tiles.csv");
  if (!index)
    throw InputError((tiles_dir / "tiles.csv").string(), 0, "cannot write the tile index");
  index << "ix,iy,min_x,min_y,size,points,file\n";

  // Each tile is built and written on its own (by up to options.threads at once); the index, the
  // overview and the summary are then put together in tile order, so the output does not depend
  // on which thread built what. A tile's overview points wait here until then.
  struct Built {
    MapTile tile;
    std::vector<LidarPoint> overview;
    size_t gathered = 0;
    size_t loads = 0;
    std::exception_ptr error;
  };
  const std::vector<std::pair<std::pair<int, int>, std::vector<size_t>>> order(buckets.begin(),
                                                                               buckets.end());
  std::vector<Built> built(order.size());
  auto build = [&](size_t b) {
    const int iy = order[b].first.first, ix = order[b].first.second;
    Built& out = built[b];
    VoxelCentroids tile(options.tile_voxel_m), coarse(options.overview_voxel_m);
    for (size_t k : order[b].second) {
      ++out.loads;
      const Eigen::Matrix3d R = clouds.T_w_l[k].R();
      const Eigen::Vector3d t = clouds.T_w_l[k].p;
      for (const LidarPoint& p : clouds.load(k)) {
        const Eigen::Vector3d q = R * Eigen::Vector3d(p.x, p.y, p.z) + t;
        if (!q.allFinite()) continue;
        if (TileOf(q.x(), inv_ov, per_tile) != ix || TileOf(q.y(), inv_ov, per_tile) != iy)
          continue;
        tile.Add(q, p.intensity);
        coarse.Add(q, p.intensity);
        ++out.gathered;
      }
    }
    if (tile.size() == 0) return;
    std::vector<LidarPoint> pts;
    pts.reserve(tile.size());
    tile.AppendTo(&pts);
    coarse.AppendTo(&out.overview);
    MapTile& mt = out.tile;
    mt.ix = ix;
    mt.iy = iy;
    mt.size = options.tile_size_m;
    mt.min_x = ix * options.tile_size_m;
    mt.min_y = iy * options.tile_size_m;
    mt.points = pts.size();
    mt.file = "tile_" + std::to_string(ix) + "_" + std::to_string(iy) + ".pcd";
    WritePcdBinary((tiles_dir / mt.file).string(), pts);
  };
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t b; (b = next.fetch_add(1)) < order.size();) {
      try {
        build(b);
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

  std::vector<LidarPoint> overview;
  for (Built& b : built) {
    if (b.error) std::rethrow_exception(b.error);
    summary.cloud_loads += b.loads;
    summary.peak_tile_input_points = std::max(summary.peak_tile_input_points, b.gathered);
    if (b.tile.file.empty()) continue;
    overview.insert(overview.end(), b.overview.begin(), b.overview.end());
    std::vector<LidarPoint>().swap(b.overview);
    const MapTile& mt = b.tile;
    char line[160];
    std::snprintf(line, sizeof(line), "%d,%d,%.3f,%.3f,%.3f,%zu,", mt.ix, mt.iy, mt.min_x, mt.min_y,
                  mt.size, mt.points);
    index << line << mt.file << "\n";
    summary.tile_points += mt.points;
    summary.tiles.push_back(mt);
  }
  index.close();
  if (!index)
    throw InputError((tiles_dir / "tiles.csv").string(), 0, "writing the tile index failed");
  summary.overview_points = overview.size();
  if (!options.overview_file.empty()) {
    WritePcdBinary((fs::path(out_dir) / options.overview_file).string(), overview);
  }
  return summary;
}

}  // namespace fusemap
