// What every run sets up before its stages: the clock, the start pose without ground truth,
// and where the GNSS factors come from.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"
#include "fusemap/io/sensor_log.h"
#include "fusemap/pipeline/config.h"
#include "graph_session.h"

namespace fusemap::pipeline {

using Clock = std::chrono::steady_clock;

/// Seconds since `a`.
double Seconds(Clock::time_point a);

/// Roll and pitch from the mean specific force of the first second (yaw 0): the start pose when
/// the log has no ground truth.
SE3 LevelledStart(const std::vector<ImuSample>& imu);

/// Where the GNSS factors come from (ctx->gnss_source), and the log's fixes in the world frame
/// when they are used; notes say which. Throws ConfigError for gnss.source "log" on a log
/// without independent fixes.
void SetUpGnss(const PipelineConfig& config, const SensorLog& log, SessionContext* ctx,
               std::vector<std::string>* notes);

}  // namespace fusemap::pipeline
