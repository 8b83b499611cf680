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
  char text[320];
  std::snprintf(text, sizeof(text),
                "lidar elevation offset estimated from the first %zu scans: %+.3f deg (mean plane "
                "thickness of the map of %d key frames %.4f m, %.4f m at 0 deg; %zu offsets "
                "tried), used as lidar.elevation_offset_deg",
                e.scans, e.offset_deg, e.keyframes, e.thickness_m, e.thickness_at_zero_m,
                e.candidates.size());
  return text;
}

}  // namespace fusemap::pipeline
