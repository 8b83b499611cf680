// The lidar's elevation offset estimated from the first scans of a log, before the run
// (lidar.estimate_elevation_offset), and the run's note on it.
#pragma once

#include <cstddef>
#include <string>

#include "fusemap/frontend/elevation.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/io/sensor_log.h"

namespace fusemap::pipeline {

/// The first scans of `log` (of its first n_scans) that pass the run's scan check, at most 300
/// and 6 M points, measured by frontend::EstimateElevationOffset with the run's odometry options.
frontend::ElevationEstimate EstimateElevationFromLog(const SensorLog& log, size_t n_scans,
                                                     const frontend::OdometryOptions& odometry);

/// One sentence for the run's notes: the offset found, the thickness at it and at 0, the scans.
std::string ElevationNote(const frontend::ElevationEstimate& e);

}  // namespace fusemap::pipeline
