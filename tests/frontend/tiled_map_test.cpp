// The tiled map: every point lands in the tile of its world x-y (boundaries belong to the upper
// tile), tiles.csv lists exactly the written tiles, the overview holds one point per overview
// voxel, and no clouds give an empty index and an empty overview; the single map of BuildVoxelMap
// is voxel-filtered, round-trips through PCD and equals a tile when it lies within one.
#include "fusemap/io/tiled_map.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/frontend/keyframe_store.h"
#include "fusemap/io/pcd.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

fs::path Scratch(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("fusemap_tiles_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p;
}

LidarPoint Pt(float x, float y, float z, float i = 0.5f) {
  LidarPoint p;
  p.x = x;
  p.y = y;
  p.z = z;
  p.intensity = i;
  return p;
}

std::vector<std::vector<std::string>> ReadCsv(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

// The clouds as the store keeps them (x, y, z, intensity records), each shared by the loader.
MapClouds FromVectors(const std::vector<std::vector<LidarPoint>>& clouds,
                      const std::vector<SE3>& poses) {
  std::vector<SharedCloud> records;
  for (const std::vector<LidarPoint>& c : clouds) {
    CloudPoints r;
    for (const LidarPoint& p : c) r.push_back({p.x, p.y, p.z, p.intensity});
    records.push_back(std::make_shared<const CloudPoints>(std::move(r)));
  }
  MapClouds mc;
  mc.count = clouds.size();
  mc.T_w_l = poses;
  mc.load = [records](size_t k) { return records[k]; };
  return mc;
}

TEST(TiledMap, PointsLandInTheTileOfTheirWorldPosition) {
  const fs::path out = Scratch("land");
  TiledMapOptions o;
  o.tile_size_m = 10.0;
  o.tile_voxel_m = 0.1;
  o.overview_voxel_m = 1.0;
  // Cloud 0 at the origin, cloud 1 shifted by (25, -5): its points land 2 tiles over, 1 down.
  const std::vector<std::vector<LidarPoint>> clouds = {
      {Pt(1.05f, 1.05f, 0.f), Pt(9.95f, 0.55f, 0.f), Pt(10.05f, 0.55f, 1.f),
       Pt(-0.05f, 3.05f, 2.f)},
      {Pt(1.05f, 1.05f, 0.f)}};
  const std::vector<SE3> poses = {SE3(), SE3(Eigen::Quaterniond::Identity(), {25.0, -5.0, 0.0})};
  const TiledMapSummary s = WriteTiledMap(out.string(), FromVectors(clouds, poses), o);
  std::set<std::pair<int, int>> got;
  for (const MapTile& t : s.tiles) got.insert({t.ix, t.iy});
  const std::set<std::pair<int, int>> want = {{0, 0}, {1, 0}, {-1, 0}, {2, -1}};
  EXPECT_EQ(got, want);
  EXPECT_EQ(s.tile_points, 5u);
  const LidarScan t00 = ReadPcd((out / "map_tiles" / "tile_0_0.pcd").string());
  ASSERT_EQ(t00.points.size(), 2u);
  for (const auto& p : t00.points) {
    EXPECT_GE(p.x, 0.f);
    EXPECT_LT(p.x, 10.f);
  }
  const LidarScan t2m1 = ReadPcd((out / "map_tiles" / "tile_2_-1.pcd").string());
  ASSERT_EQ(t2m1.points.size(), 1u);
  EXPECT_NEAR(t2m1.points[0].x, 26.05f, 1e-4);
  EXPECT_NEAR(t2m1.points[0].y, -3.95f, 1e-4);
  // The index: one line per tile, the columns as specified, the files present.
  const auto rows = ReadCsv(out / "map_tiles" / "tiles.csv");
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0],
            (std::vector<std::string>{"ix", "iy", "min_x", "min_y", "size", "points", "file"}));
  for (size_t r = 1; r < rows.size(); ++r) {
    ASSERT_EQ(rows[r].size(), 7u);
    EXPECT_DOUBLE_EQ(std::stod(rows[r][2]), 10.0 * std::stoi(rows[r][0]));
    EXPECT_DOUBLE_EQ(std::stod(rows[r][3]), 10.0 * std::stoi(rows[r][1]));
    EXPECT_TRUE(fs::exists(out / "map_tiles" / rows[r][6])) << rows[r][6];
  }
  EXPECT_TRUE(fs::exists(out / "map.pcd"));
  fs::remove_all(out);
}

TEST(TiledMap, BoundariesBelongToTheUpperTile) {
  TiledMapOptions o;
  o.tile_size_m = 100.0;
  o.overview_voxel_m = 0.5;
  EXPECT_EQ(TileIndex(0.0, o), 0);
  EXPECT_EQ(TileIndex(99.999, o), 0);
  EXPECT_EQ(TileIndex(100.0, o), 1);
  EXPECT_EQ(TileIndex(-1e-9, o), -1);
  EXPECT_EQ(TileIndex(-100.0, o), -1);
  EXPECT_EQ(TileIndex(-100.001, o), -2);

  // A cloud straddling x = 100 is split, each point written once.
  const fs::path out = Scratch("boundary");
  std::vector<std::vector<LidarPoint>> clouds(1);
  for (int i = 0; i < 40; ++i) clouds[0].push_back(Pt(98.f + 0.1f * i, 5.f, 0.f));
  o.tile_voxel_m = 0.05;
  const TiledMapSummary s = WriteTiledMap(out.string(), FromVectors(clouds, {SE3()}), o);
  ASSERT_EQ(s.tiles.size(), 2u);
  size_t total = 0;
  for (const MapTile& t : s.tiles) {
    const LidarScan c = ReadPcd((out / "map_tiles" / t.file).string());
    for (const auto& p : c.points) {
      EXPECT_GE(p.x, t.min_x - 1e-4);
      EXPECT_LT(p.x, t.min_x + t.size);
    }
    total += c.points.size();
  }
  EXPECT_EQ(total, 40u);
  fs::remove_all(out);
}

TEST(TiledMap, OverviewHasOnePointPerOverviewVoxelAndTilesAreFiner) {
  const fs::path out = Scratch("overview");
  TiledMapOptions o;
  o.tile_size_m = 8.0;
  o.tile_voxel_m = 0.25;
  o.overview_voxel_m = 2.0;
  // A 20 x 20 m plane sampled every 0.1 m, through a store, in two clouds with poses.
  frontend::KeyFrameCloudStore store;
  std::vector<LidarPoint> half;
  for (int i = 0; i < 100; ++i) {
    for (int j = 0; j < 200; ++j) half.push_back(Pt(0.1f * i + 0.05f, 0.1f * j + 0.05f, 0.f));
  }
  store.Put(0, half);
  store.Put(1, half);
  MapClouds mc;
  mc.count = 2;
  mc.T_w_l = {SE3(), SE3(Eigen::Quaterniond::Identity(), {10.0, 0.0, 0.0})};
  mc.bounds_l = {store.Bounds(0), store.Bounds(1)};
  mc.load = [&store](size_t k) { return store.Points(static_cast<int>(k)); };
  const TiledMapSummary s = WriteTiledMap(out.string(), mc, o);
  // 20 / 2 = 10 overview voxels per axis; 20 / 0.25 = 80 tile voxels per axis.
  EXPECT_EQ(s.overview_points, 100u);
  EXPECT_EQ(s.tile_points, 6400u);
  const LidarScan ov = ReadPcd((out / "map.pcd").string());
  ASSERT_EQ(ov.points.size(), 100u);
  std::set<std::pair<int, int>> cells;
  for (const auto& p : ov.points) {
    cells.insert(
        {static_cast<int>(std::floor(p.x / 2.0)), static_cast<int>(std::floor(p.y / 2.0))});
    // Centroid of a full 2 m cell of the 0.1 m lattice: the cell centre.
    EXPECT_NEAR(std::fmod(p.x, 2.0f), 1.0f, 1e-3);
  }
  EXPECT_EQ(cells.size(), 100u);
  // 20 m over 8 m tiles: 3 x 3 tiles.
  EXPECT_EQ(s.tiles.size(), 9u);
  fs::remove_all(out);
}

std::string Bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(TiledMap, ThreadsWriteTheSameBytes) {
  // Forty random clouds over 60 x 60 m, 10 m tiles: one thread and three give the same files.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-8.f, 8.f);
  std::vector<std::vector<LidarPoint>> clouds(40);
  std::vector<SE3> poses;
  for (size_t k = 0; k < clouds.size(); ++k) {
    for (int i = 0; i < 500; ++i) clouds[k].push_back(Pt(u(rng), u(rng), 0.1f * u(rng)));
    poses.push_back(SE3(Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * k, Eigen::Vector3d::UnitZ())),
                        {1.3 * k, 0.7 * k, 0.0}));
  }
  TiledMapOptions o;
  o.tile_size_m = 10.0;
  o.tile_voxel_m = 0.2;
  o.overview_voxel_m = 1.0;
  const fs::path one = Scratch("threads1"), three = Scratch("threads3");
  const TiledMapSummary a = WriteTiledMap(one.string(), FromVectors(clouds, poses), o);
  o.threads = 3;
  const TiledMapSummary b = WriteTiledMap(three.string(), FromVectors(clouds, poses), o);
  ASSERT_GT(a.tiles.size(), 10u);
  EXPECT_EQ(a.tiles.size(), b.tiles.size());
  EXPECT_EQ(a.cloud_loads, b.cloud_loads);
  EXPECT_EQ(a.peak_tile_input_points, b.peak_tile_input_points);
  EXPECT_EQ(Bytes(one / "map.pcd"), Bytes(three / "map.pcd"));
  EXPECT_EQ(Bytes(one / "map_tiles" / "tiles.csv"), Bytes(three / "map_tiles" / "tiles.csv"));
  for (const MapTile& t : a.tiles) {
    EXPECT_EQ(Bytes(one / "map_tiles" / t.file), Bytes(three / "map_tiles" / t.file)) << t.file;
  }
  o.threads = 0;
  EXPECT_THROW(WriteTiledMap(three.string(), FromVectors(clouds, poses), o), ConfigError);
  fs::remove_all(one);
  fs::remove_all(three);
}

TEST(TiledMap, NoCloudsGiveAnEmptyIndexAndOverview) {
  const fs::path out = Scratch("empty");
  const TiledMapSummary s = WriteTiledMap(out.string(), MapClouds{}, TiledMapOptions{});
  EXPECT_TRUE(s.tiles.empty());
  const auto rows = ReadCsv(out / "map_tiles" / "tiles.csv");
  EXPECT_EQ(rows.size(), 1u);
  EXPECT_EQ(ReadPcd((out / "map.pcd").string()).points.size(), 0u);
  fs::remove_all(out);
}

TEST(TiledMap, BadOptionsAreConfigErrors) {
  TiledMapOptions o;
  o.tile_size_m = 0.0;
  EXPECT_THROW(WriteTiledMap("/nonexistent", MapClouds{}, o), ConfigError);
  o.tile_size_m = 100.0;
  o.overview_voxel_m = 3.0;  // 100 / 3 is not whole
  EXPECT_THROW(WriteTiledMap("/nonexistent", MapClouds{}, o), ConfigError);
  o.overview_voxel_m = 1.0;
  o.tile_voxel_m = -0.1;
  EXPECT_THROW(WriteTiledMap("/nonexistent", MapClouds{}, o), ConfigError);
  MapClouds mc;
  mc.count = 2;
  mc.T_w_l = {SE3()};
  o.tile_voxel_m = 0.1;
  EXPECT_THROW(WriteTiledMap("/nonexistent", mc, o), Error);
}

TEST(TiledMap, ALoaderGivingNoCloudIsAnError) {
  const fs::path out = Scratch("no_cloud");
  MapClouds mc;
  mc.count = 1;
  mc.T_w_l = {SE3()};
  mc.load = [](size_t) { return SharedCloud(); };
  EXPECT_THROW(WriteTiledMap(out.string(), mc, TiledMapOptions{}), Error);
  EXPECT_THROW(BuildVoxelMap(mc, 0.5), Error);
  fs::remove_all(out);
}

TEST(VoxelMap, VoxelFilteredMapRoundTripsThroughPcd) {
  std::vector<std::vector<LidarPoint>> clouds(2, std::vector<LidarPoint>(1000));
  for (size_t i = 0; i < 1000; ++i) {
    clouds[0][i] = Pt(0.01f * static_cast<float>(i), 0.f, 0.f, 2.f);  // a 10 m line along x
    clouds[1][i] = Pt(0.01f * static_cast<float>(i), 0.f, 0.f, 4.f);
  }
  // The second cloud is the same line seen from 5 m further along x: the map overlaps them.
  const std::vector<SE3> poses{SE3(),
                               SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-5, 0, 0))};
  const std::vector<LidarPoint> map = BuildVoxelMap(FromVectors(clouds, poses), 0.5);
  EXPECT_EQ(map.size(), 30u);  // x in [-5, 10): 30 voxels of 0.5 m
  for (const LidarPoint& p : map) {
    EXPECT_GE(p.intensity, 2.f);
    EXPECT_LE(p.intensity, 4.f);
  }
  const fs::path dir = Scratch("voxel_map");
  fs::create_directories(dir);
  WritePcdBinary((dir / "map.pcd").string(), map);
  EXPECT_EQ(ReadPcd((dir / "map.pcd").string()).points.size(), map.size());
  fs::remove_all(dir);
  EXPECT_THROW(BuildVoxelMap(FromVectors({clouds[0]}, poses), 0.5), Error);
  EXPECT_THROW(BuildVoxelMap(FromVectors(clouds, poses), 0.0), ConfigError);
}

TEST(VoxelMap, AMapWithinOneTileIsThatTile) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.5f, 40.f);
  std::vector<std::vector<LidarPoint>> clouds(3, std::vector<LidarPoint>(2000));
  for (auto& c : clouds) {
    for (LidarPoint& p : c) p = Pt(u(rng), u(rng), 0.1f * u(rng), u(rng));
  }
  const std::vector<SE3> poses{SE3(), SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(3, 2, 0)),
                               SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(7, 1, 0))};
  const MapClouds mc = FromVectors(clouds, poses);
  const fs::path out = Scratch("one_tile");
  TiledMapOptions o;
  o.tile_voxel_m = 0.5;
  const TiledMapSummary s = WriteTiledMap(out.string(), mc, o);
  ASSERT_EQ(s.tiles.size(), 1u);
  const std::vector<LidarPoint> map = BuildVoxelMap(mc, 0.5);
  const std::vector<LidarPoint> tile =
      ReadPcd((out / "map_tiles" / s.tiles[0].file).string()).points;
  ASSERT_EQ(map.size(), tile.size());
  for (size_t i = 0; i < map.size(); ++i) {
    EXPECT_EQ(map[i].x, tile[i].x);
    EXPECT_EQ(map[i].y, tile[i].y);
    EXPECT_EQ(map[i].z, tile[i].z);
    EXPECT_EQ(map[i].intensity, tile[i].intensity);
  }
  fs::remove_all(out);
}

}  // namespace
}  // namespace fusemap
