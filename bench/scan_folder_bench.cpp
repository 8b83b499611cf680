// Reading a scan folder through its ScanLoader, as `fusemap run` does: scans per second.
//  - BM_ScanFolderSynthetic/FORMAT: 200 scans of 12,800 points (the Ouster key frames' size;
//    seeded random points) written to a temp folder as binary PCD, PLY or KITTI .bin, then the
//    folder indexed (ReadScanFolder) and every scan loaded.
//  - BM_ScanFolderOuster: the real 281-scan Ouster folder (../shared/data/real/
//    ouster_riverside02_kf281, ~12.8k points a scan, binary PCD), when present.
// Run with --benchmark_repetitions=5 for medians (make bench does); target >= 1000 scans/s.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>
#include <string>

#include "fusemap/io/pcd.h"
#include "fusemap/io/ply.h"
#include "fusemap/io/scan_folder.h"

namespace fs = std::filesystem;
using namespace fusemap;

namespace {

constexpr int kScans = 200;
constexpr int kPoints = 12800;

std::vector<LidarPoint> RandomScan(std::mt19937& rng) {
  std::uniform_real_distribution<float> xy(-60.0f, 60.0f), z(-2.0f, 8.0f), in(0.0f, 255.0f);
  std::vector<LidarPoint> pts(kPoints);
  for (LidarPoint& p : pts) {
    p.x = xy(rng);
    p.y = xy(rng);
    p.z = z(rng);
    p.intensity = in(rng);
  }
  return pts;
}

// A folder of kScans scans in `format`, written once per format and process.
std::string SyntheticFolder(ScanFileFormat format) {
  const std::string ext = ScanFileFormatName(format);
  const fs::path dir = fs::temp_directory_path() /
                       ("fusemap_scan_folder_bench_" + std::to_string(::getpid()) + "_" + ext);
  if (fs::exists(dir / "times.txt")) return dir.string();
  fs::create_directories(dir / "Scans");
  std::mt19937 rng(7);
  std::ofstream times(dir / "times.txt");
  times << std::fixed << std::setprecision(6);
  for (int i = 0; i < kScans; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.%s", i, ext.c_str());
    const std::string path = (dir / "Scans" / name).string();
    const std::vector<LidarPoint> pts = RandomScan(rng);
    if (format == ScanFileFormat::kPcd) {
      WritePcdBinary(path, pts);
    } else if (format == ScanFileFormat::kPly) {
      WritePlyBinary(path, pts);
    } else {
      std::ofstream out(path, std::ios::binary);
      for (const LidarPoint& p : pts) {
        const float r[4] = {p.x, p.y, p.z, p.intensity};
        out.write(reinterpret_cast<const char*>(r), sizeof(r));
      }
    }
    times << 1577836980.0 + 0.1 * i << "\n";
  }
  return dir.string();
}

void ReadFolder(benchmark::State& state, const std::string& dir) {
  size_t points = 0, scans = 0;
  for (auto _ : state) {
    const SensorLog log = ReadScanFolder(dir);
    for (size_t i = 0; i < log.scans.size(); ++i) {
      const LidarScan s = log.LoadScan(i);
      points += s.points.size();
      benchmark::DoNotOptimize(s.points.data());
    }
    scans += log.scans.size();
  }
  state.SetItemsProcessed(static_cast<int64_t>(scans));  // items/s = scans/s
  state.counters["points_per_scan"] =
      scans ? static_cast<double>(points) / static_cast<double>(scans) : 0.0;
}

void BM_ScanFolderSynthetic(benchmark::State& state) {
  const auto format = static_cast<ScanFileFormat>(state.range(0));
  const std::string dir = SyntheticFolder(format);
  state.SetLabel(ScanFileFormatName(format));
  ReadFolder(state, dir);
}
BENCHMARK(BM_ScanFolderSynthetic)
    ->Arg(static_cast<int>(ScanFileFormat::kPcd))
    ->Arg(static_cast<int>(ScanFileFormat::kPly))
    ->Arg(static_cast<int>(ScanFileFormat::kKittiBin))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_ScanFolderOuster(benchmark::State& state) {
  const fs::path dir = fs::path(FUSEMAP_DATA_DIR) / "real" / "ouster_riverside02_kf281";
  if (!fs::exists(dir)) {
    state.SkipWithError(("real data not found: " + dir.string()).c_str());
    return;
  }
  ReadFolder(state, dir.string());
}
BENCHMARK(BM_ScanFolderOuster)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
