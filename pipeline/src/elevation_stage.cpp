#include "elevation_stage.h"

#include <cstdio>
#include <vector>

#include "fusemap/pipeline/scan_check.h"

namespace fusemap::pipeline {

frontend::ElevationEstimate EstimateElevationFromLog(const SensorLog& log, size_t n_scans,
                                                     const frontend::OdometryOptions& odometry) {
  constexpr size_t kMaxScans = 300;
  constexpr size_t kMaxPoints = 6'000'000;  // about 150 MB of scans held at once
  std::vector<LidarScan> scans;
  size_t points = 0;
  for (size_t i = 0; i < n_scans && scans.size() < kMaxScans && points < kMaxPoints; ++i) {
    LidarScan scan = log.LoadScan(i);
    if (CheckScan(scan) != ScanFault::kNone) continue;
    points += scan.points.size();
    scans.push_back(std::move(scan));
  }
  return frontend::EstimateElevationOffset(scans, odometry);
}

std::string ElevationNote(const frontend::ElevationEstimate& e) {
  char text[400];
  std::snprintf(text, sizeof(text),
                "lidar elevation offset estimated from the first %zu scans: best %+.3f deg (mean "
                "plane thickness of the map of %d key frames %.5f m, %.5f m at 0 deg, noise "
                "%.5f m; %zu offsets tried); %s",
                e.scans, e.best_deg, e.keyframes, e.thickness_m, e.thickness_at_zero_m, e.noise_m,
                e.candidates.size(),
                e.significant ? "used as lidar.elevation_offset_deg"
                              : "not more than 3 noise thinner than at 0: offset 0 kept");
  return text;
}

}  // namespace fusemap::pipeline
