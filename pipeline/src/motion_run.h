// Logs without lidar (a bag of IMU + wheel odometry, optionally GNSS): the body dead-reckoned
// from the encoder speed and the gyro, key frames cut from it by encoder distance or time, the
// wheel frame's rotation found from the data when the log does not give it, and the start
// heading and position from the fixes when they are used.
#pragma once

#include <string>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/io/sensor_log.h"
#include "fusemap/pipeline/config.h"
#include "graph_session.h"

namespace fusemap::pipeline {

/// The dead-reckoned body trajectory and the key frames cut from it.
struct MotionFrames {
  std::vector<StampedPose> dead_reckoning;  ///< T_w_b at every gyro stamp of the span
  std::vector<KeyFrameInput> keyframes;     ///< odo_body and odometry from dead_reckoning
  double distance_m = 0.0;                  ///< encoder distance over the span
};

/// Integrates the encoder speed (along R_b_o x) and the gyro (less bg) from T_w_b0 over the span
/// both streams cover, and cuts key frames (MotionConfig). Throws InputError naming the log when
/// the streams do not overlap or have gaps above 0.5 s.
MotionFrames DeadReckon(const MotionConfig& config, const SensorLog& log, const SE3& T_w_b0,
                        const Eigen::Vector3d& bg);

/// R_b_o from the data, for a log that does not give the wheel frame: z_o along the mean
/// specific force (up), x_o along the horizontal direction in which the specific force follows
/// the encoder's acceleration. Lever arm zero. Throws Error when the drive never accelerates.
SE3 EstimateWheelFrame(const SensorLog& log);

/// Rotates (about the vertical) and shifts frames->dead_reckoning and the key frames so that
/// the antenna positions fit the used fixes of ctx (2-D rigid least squares). False (nothing
/// moved) when the fixes span less than 5 m.
bool AlignToFixes(const SessionContext& ctx, MotionFrames* frames, std::string* note);

/// Horizontal distance of the key-frame trajectory (interpolated, antenna at p_b_a) to the fixes
/// of ctx->gnss_all within [from_ns, to_ns].
struct FixDistance {
  size_t fixes = 0;
  double rms_m = 0.0, mean_m = 0.0, max_m = 0.0;
};
FixDistance HorizontalDistanceToFixes(const std::vector<StampedPose>& trajectory,
                                      const SessionContext& ctx, int64_t from_ns, int64_t to_ns);

}  // namespace fusemap::pipeline

namespace fusemap::pipeline {

/// With noise.from_log, the densities the log states (SensorLog::stated_noise) replace the
/// configured IMU white noises and wheel noises, each with a note naming its source.
void ApplyStatedNoise(const SensorLog& log, PipelineConfig* config,
                      std::vector<std::string>* notes);

/// noise.from_rest: the per-axis IMU densities of the log's longest standstill (at least 5 s of
/// wheel speeds at rest, EstimateRestNoise) become noise.imu.*_white_xyz, with a note; a note
/// says so when there is none. ApplyStatedNoise calls it when the log states IMU noise.
void ApplyRestNoise(const SensorLog& log, PipelineConfig* config, std::vector<std::string>* notes);

}  // namespace fusemap::pipeline
