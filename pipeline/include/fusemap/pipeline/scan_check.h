// What a scan must look like before it reaches the front end: points a lidar can have measured.
// A scan that fails is skipped by the run and counted under its reason (report.json
// "skipped_scans_by_reason"), never registered: a file of random bytes decodes to floats that
// are mostly beyond any sensor's range, and the few left would drag the odometry.
#pragma once

#include <cstddef>

#include "fusemap/core/types.h"

namespace fusemap::pipeline {

enum class ScanFault {
  kNone,
  kBeyondRange,  ///< more than max_far_fraction of the finite points beyond max_range_m
  kSinglePoint,  ///< every finite point within min_extent_m of one place
  kNoSpread,     ///< the points lie on one line or in a blob (second spread < min_spread_m)
};

/// The reason as report.json names it: "beyond_sensor_range", "all_at_one_point",
/// "non_physical_spread" ("" for kNone).
const char* ScanFaultName(ScanFault fault);

struct ScanCheckOptions {
  double max_range_m = 1000.0;     ///< beyond what any vehicle lidar measures
  double max_far_fraction = 0.01;  ///< share of finite points allowed beyond max_range_m
  double min_extent_m = 1e-3;      ///< a smaller bounding box is one point
  /// A scene seen by a lidar spans at least a plane (the ground, a wall): the second largest
  /// standard deviation about the centroid is at least this much.
  double min_spread_m = 0.05;
};

/// Checks the finite points of `scan` (non-finite ones are the front end's to drop). A scan
/// with fewer than 3 finite points passes: the front end skips it for too few points.
ScanFault CheckScan(const LidarScan& scan, const ScanCheckOptions& options = {});

}  // namespace fusemap::pipeline
