// A run of a log without lidar: key frames from the IMU + wheel dead reckoning (motion_run.h),
// the graph of IMU, wheel and GNSS factors, the trajectory and the report; map.pcd is empty.
#pragma once

#include <string>

#include "fusemap/io/sensor_log.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "run_setup.h"

namespace fusemap::pipeline {

/// `bag`: the log is a ROS bag (its wheel frame may be estimated from the data). `result` holds
/// what RunPipeline filled in before it found no scans; `t_start` is the run's start.
RunResult RunWithoutLidar(const PipelineConfig& config, bool bag, SensorLog log, RunResult result,
                          const std::string& out_dir, const RunOptions& options,
                          Clock::time_point t_start);

}  // namespace fusemap::pipeline
