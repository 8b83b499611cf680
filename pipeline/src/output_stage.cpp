#include "output_stage.h"

#include <algorithm>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "fusemap/core/error.h"
#include "fusemap/eval/map_sharpness.h"
#include "fusemap/io/g2o.h"
#include "fusemap/io/pcd.h"
#include "fusemap/io/tiled_map.h"
#include "fusemap/io/trajectory_io.h"
#include "fusemap/pipeline/run_files.h"

namespace fusemap::pipeline {
namespace {

namespace fs = std::filesystem;

// Moves `from` to `to`; into an existing folder file by file, so that what else it holds stays.
void MoveInto(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  if (fs::is_directory(from) && fs::is_directory(to)) {
    std::vector<fs::path> entries;  // listed first: the loop below empties the folder
    for (const auto& e : fs::directory_iterator(from)) entries.push_back(e.path());
    for (const fs::path& e : entries) MoveInto(e, to / e.filename());
    return;
  }
  if (fs::is_directory(to)) fs::remove_all(to, ec);
  fs::rename(from, to, ec);
  if (ec) throw InputError(to.string(), 0, "cannot move into place: " + ec.message());
}

// The key-frame clouds at the optimized lidar poses T_w_b * T_b_l, for the map writers.
MapClouds PlacedClouds(const std::vector<StampedPose>& kf_traj, const SE3& T_b_l,
                       SharedCloudStore& store) {
  MapClouds clouds;
  clouds.count = kf_traj.size();
  clouds.load = [&store](size_t k) { return store.Points(static_cast<int>(k)); };
  for (size_t k = 0; k < kf_traj.size(); ++k) {
    clouds.T_w_l.push_back(SE3(kf_traj[k].q, kf_traj[k].p) * T_b_l);
    clouds.bounds_l.push_back(store.Bounds(static_cast<int>(k)));
  }
  return clouds;
}

void WriteMap(const fs::path& partial, const MapConfig& config, const MapClouds& clouds,
              RunResult* result) {
  if (config.tiled) {
    TiledMapOptions to;
    to.tile_size_m = config.tile_size_m;
    to.tile_voxel_m = config.voxel_m;
    to.overview_voxel_m = config.overview_voxel_m;
    to.threads = 2;  // the store hands out under its mutex; reading the records runs in parallel
    const TiledMapSummary tiles = WriteTiledMap(partial.string(), clouds, to);
    result->map_points = tiles.overview_points;
    result->map_tiles = tiles.tiles.size();
    result->map_tile_points = tiles.tile_points;
    return;
  }
  const std::vector<LidarPoint> map = BuildVoxelMap(clouds, config.voxel_m);
  result->map_points = map.size();
  WritePcdBinary((partial / "map.pcd").string(), map);
}

}  // namespace

void WriteText(const fs::path& path, const std::string& text) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) throw InputError(path.string(), 0, "cannot write the file");
}

fs::path PrepareOutput(const std::string& out_dir) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec || !fs::is_directory(out_dir)) {
    throw InputError(out_dir, 0,
                     "cannot create the output folder" + (ec ? ": " + ec.message() : ""));
  }
  const fs::path partial = fs::path(out_dir) / ".partial";
  fs::remove_all(partial, ec);
  fs::remove_all(fs::path(out_dir) / ".clouds", ec);  // key-frame clouds of an aborted run
  fs::remove(fs::path(out_dir) / "report.json", ec);  // a stale report must not look current
  fs::create_directories(partial, ec);
  const fs::path probe = partial / ".write_test";
  std::ofstream test(probe);
  test << "x";
  test.close();
  if (ec || !test) throw InputError(out_dir, 0, "the output folder is not writable");
  fs::remove(probe, ec);
  return partial;
}

void Commit(const fs::path& partial, const fs::path& out_dir) {
  const bool had_manifest = RemovePreviousRun(out_dir.string());
  std::vector<fs::path> entries;
  for (const auto& e : fs::directory_iterator(partial)) {
    if (e.path().filename() != "report.json") entries.push_back(e.path());
  }
  std::sort(entries.begin(), entries.end());
  entries.push_back(partial / "report.json");
  for (const fs::path& from : entries) {
    const fs::path to = out_dir / from.filename();
    std::error_code ec;
    if (!had_manifest && fs::is_directory(to)) fs::remove_all(to, ec);
    MoveInto(from, to);
  }
  std::error_code ec;
  fs::remove_all(partial, ec);
}

std::string TimingCsv(const std::vector<double>& frontend_s, const std::vector<double>& backend_s,
                      const std::vector<int>& keyframes) {
  std::ostringstream csv;
  csv << "scan,keyframes,frontend_s,backend_s\n" << std::setprecision(6);
  for (size_t i = 0; i < frontend_s.size(); ++i) {
    csv << i << ',' << keyframes[i] << ',' << frontend_s[i] << ',' << backend_s[i] << '\n';
  }
  return csv.str();
}

void WriteRunFiles(const fs::path& partial, const PipelineConfig& config,
                   const std::vector<StampedPose>& kf_traj,
                   const std::vector<StampedPose>& odom_traj, const SE3& T_b_l,
                   SharedCloudStore& store, const PoseGraph& g2o, const std::string& timing_csv,
                   RunResult* result) {
  const Trajectory kf_trajectory = TrajectoryFromStampedPoses(kf_traj, "keyframes");
  WriteTumTrajectory((partial / "keyframes.tum").string(), kf_trajectory);
  WriteKittiTrajectory((partial / "keyframes.kitti").string(), kf_trajectory);
  WriteTumTrajectory((partial / "odometry.tum").string(),
                     TrajectoryFromStampedPoses(odom_traj, "odometry"));
  const MapClouds clouds = PlacedClouds(kf_traj, T_b_l, store);
  WriteMap(partial, config.map, clouds, result);
  WriteG2o((partial / "graph.g2o").string(), g2o);
  WriteText(partial / "timing.csv", timing_csv);
  // Map sharpness: the key-frame clouds at the optimized poses (comparable between runs and
  // trajectories over the same scans, needs no ground truth), the store's records read in
  // place, one cloud at a time.
  eval::MapSharpnessAccumulator sharpness;
  for (size_t k = 0; k < clouds.count; ++k) {
    const frontend::SharedCloud cloud = store.Points(static_cast<int>(k));
    const Eigen::Matrix3d R = clouds.T_w_l[k].R();
    for (const frontend::CloudPoint& p : *cloud) sharpness.Add(R * p.xyz() + clouds.T_w_l[k].p);
  }
  const eval::MapSharpness ms = sharpness.Result();
  result->map_thickness_m = ms.mean_thickness;
  result->map_thickness_voxels = ms.voxels;
}

}  // namespace fusemap::pipeline
