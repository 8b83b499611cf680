// What every run sets up before its stages: the clock, the start pose without ground truth,
// and where the GNSS factors come from.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "dataset.h"
#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"
#include "fusemap/io/sensor_log.h"
#include "fusemap/pipeline/config.h"
#include "graph_session.h"
#include "odometry_prior.h"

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

/// A lidar run's inputs beside the log: the lidar extrinsics and the --odometry / --reference
/// poses, read before any output exists.
struct LidarRunInputs {
  SE3 T_b_l;  ///< the log's, or extrinsics.rpy_b_l_deg / t_b_l with extrinsics.override_T_b_l
  std::optional<ExternalPoses> prior;  ///< --odometry
  std::vector<StampedPose> reference;  ///< --reference (body poses)
  std::string reference_format;
  /// What the run is scored against: the reference when given, else the log's ground truth.
  const std::vector<StampedPose>& Truth(const SensorLog& log) const {
    return reference.empty() ? log.ground_truth : reference;
  }
};

/// The lidar's extrinsic T_b_l: the log's, or extrinsics.rpy_b_l_deg / t_b_l with
/// extrinsics.override_T_b_l.
SE3 LidarExtrinsic(const PipelineConfig& config, const SensorLog& log);

/// Reads the lidar run's inputs; sets result->reference_path and result->evaluated_against.
LidarRunInputs ReadLidarRunInputs(const PipelineConfig& config, const SensorLog& log,
                                  const RunOptions& options, RunResult* result);

/// The sessions' context of a lidar run (the cloud source is the front end's to set), with the
/// notes on the inputs, the GNSS source and the factors the log cannot feed.
SessionContext LidarSessionContext(const PipelineConfig& config, const SensorLog& log,
                                   DatasetKind kind, const LidarRunInputs& in,
                                   const RunOptions& options, RunResult* result);

/// The body's start pose T_w_b0 and where it came from.
struct StartPose {
  SE3 T_w_b0;
  std::string source;           ///< one phrase, e.g. "the ground truth at the first scan ..."
  bool from_reference = false;  ///< taken from the ground truth
};

/// The start pose: the ground truth at the first scan (unless input.reference_inputs is false),
/// else the --odometry file's first pose, else levelled from the accelerometer (else identity);
/// a note says which.
StartPose LidarStartPose(const SensorLog& log, const SessionContext& ctx, const LidarRunInputs& in,
                         std::vector<std::string>* notes);

/// With input.reference_inputs false: the streams the reader marks as derived from the log's
/// reference (SensorLog::stream_sources, e.g. KITTI raw's OXTS vf as wheel speed) are emptied,
/// and notes say so and, with ground truth, that only its SE(3)-aligned errors compare. Else
/// nothing.
void DropReferenceDerivedStreams(const PipelineConfig& config, SensorLog* log,
                                 std::vector<std::string>* notes);

}  // namespace fusemap::pipeline
