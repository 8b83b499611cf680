// The lidar's clock against the IMU's (lidar.time_offset_s, lidar.estimate_time_offset): the
// offset estimated before the run from the first scans' lidar odometry and the gyro, applied to
// every scan stamp, and the run's note on it.
#pragma once

#include <string>
#include <vector>

#include "fusemap/frontend/odometry.h"
#include "fusemap/frontend/time_offset.h"
#include "fusemap/io/sensor_log.h"
#include "fusemap/pipeline/config.h"

namespace fusemap::pipeline {

/// The first n_scans scans of `log` that pass the run's scan check registered by a lidar
/// odometry with `odometry`'s options, the sweeps deskewed with the gyro (its bias estimated by
/// the odometry) and the constant-velocity prediction, measured by frontend::EstimateTimeOffset
/// against log.imu.
frontend::TimeOffsetEstimate EstimateTimeOffsetFromLog(const SensorLog& log, size_t n_scans,
                                                       frontend::OdometryOptions odometry);

/// lidar.time_offset_s when not 0, else with lidar.estimate_time_offset the estimate (when the
/// log has an IMU), applied to the log's scan stamps (ShiftLidarClock), with a note.
void ApplyLidarTimeOffset(const PipelineConfig& config, const frontend::OdometryOptions& odometry,
                          SensorLog* log, std::vector<std::string>* notes);

}  // namespace fusemap::pipeline
