// The configuration of `fusemap run`: every parameter with its default, read from YAML (unknown
// keys and out-of-range values throw ConfigError naming the dotted field) and written back as
// the exact YAML a run used. docs/config.md documents every key.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "fusemap/backend/factor_switches.h"
#include "fusemap/preintegration/imu_noise.h"

namespace fusemap::pipeline {

/// Bag topics: empty = the bag's one topic of the sensor's message type (none: not read).
struct InputConfig {
  int max_scans = 0;        ///< 0: every scan of the log
  std::string topic_imu;    ///< ROS bags only: sensor_msgs/Imu
  std::string topic_lidar;  ///< sensor_msgs/PointCloud2
  std::string topic_gnss;   ///< sensor_msgs/NavSatFix
  std::string topic_wheel;  ///< nav_msgs/Odometry or geometry_msgs/TwistStamped
  /// false: no input is derived from the log's reference (ground truth): no wheel stream the
  /// reader marks reference-derived (KITTI raw's OXTS vf), no GNSS from the ground truth, the
  /// start pose levelled from the IMU (yaw 0) and the start velocity from the first lidar
  /// motion; the evaluation is then meaningful SE(3)-aligned only.
  bool reference_inputs = true;
};

struct ExtrinsicsConfig {
  bool override_T_b_l = false;  ///< true: t_b_l / rpy_b_l_deg replace the dataset's calibration
  Eigen::Vector3d t_b_l = Eigen::Vector3d::Zero();        ///< lidar in body [m]
  Eigen::Vector3d rpy_b_l_deg = Eigen::Vector3d::Zero();  ///< roll, pitch, yaw [deg]
};

struct OdometryConfig {
  bool deskew = true;
  bool use_imu_rotation = false;   ///< gyro rotation for prediction and deskew
  bool use_imu_for_deskew = true;  ///< gyro rotation for the deskew only (with an IMU)
  /// Re-deskews of each registered scan with its own step's rate, each refining the
  /// registration (frontend::OdometryOptions::deskew_iterations); 0 .. 3, 0 off.
  int deskew_iterations = 0;
  /// With the gyro read by the front end, its bias estimated from the registered rotations
  /// (frontend::OdometryOptions::estimate_gyro_bias).
  bool estimate_gyro_bias = true;
  double min_range_m = 3.0;
  double max_range_m = 100.0;
  double map_voxel_m = 1.0;
  double source_voxel_m = 1.5;
  double keyframe_voxel_m = 0.5;
  double keyframe_distance_m = 2.0;
  double keyframe_angle_deg = 10.0;
  int local_map_keyframes = 20;
  /// The options that decide whether a scan is skipped (see frontend::OdometryOptions).
  double max_jump_translation_m = 3.0;  ///< result vs the hypothesis it started from
  double max_jump_rotation_deg = 15.0;
  int min_points = 100;               ///< fewer downsampled points: skipped
  double initial_threshold_m = 2.0;   ///< correspondence gate until the motion model settles
  double min_threshold_m = 0.1;       ///< the adaptive gate never goes below this
  bool adapt_to_scan = true;          ///< voxels and min range follow the scan's size
  bool retry = true;                  ///< a failed registration is retried wider before a skip
  int max_failures_before_reset = 3;  ///< failed scans in a row before a new local map; 0 never
  /// Registration directions constrained less than this (eigenvalue of the range-scaled,
  /// weight-normalised Hessian) keep the prediction and carry no information; 0 off.
  double degeneracy_threshold = 0.0;
  /// A result further than this from the motion model's prediction [m] is checked against a
  /// rotation-first solve (rotation alone, then the pose); 0 off.
  double rotation_first_distance_m = 0.3;
  /// ... only while each of the last five tracked scans moved less than this [m].
  double rotation_first_max_step_m = 1.0;
  /// With --odometry: a scan that cannot be registered is placed by the prior's motion as a key
  /// frame with the odometry factor alone (counted apart) instead of being skipped.
  bool place_by_prior = true;
};

/// Intrinsic calibration of a spinning lidar (frontend/elevation.h).
struct LidarConfig {
  /// Every point's elevation raised by this [deg] (range and azimuth kept) before the odometry
  /// takes it; 0: the points as the log has them.
  double elevation_offset_deg = 0.0;
  /// Before the run, the offset estimated from the first scans (the one in +-0.4 deg whose
  /// lidar odometry gives the thinnest map of the first 40 key frames, when thinner than at 0
  /// by more than 3 noise) and used as elevation_offset_deg, which must then be 0; the run's
  /// notes give the figures.
  bool estimate_elevation_offset = false;
  /// The lidar's stamps minus the IMU's clock [s]: every scan stamp less this before the run
  /// (ShiftLidarClock); 0: the stamps as the log has them.
  double time_offset_s = 0.0;
  /// Before the run, when time_offset_s is 0 (a configured offset is used as given), the offset
  /// estimated from the first time_offset_scans scans' registered rotations against the gyro
  /// (frontend::EstimateTimeOffset) and used; kept at 0 when not significant; the run's notes
  /// give the figures.
  bool estimate_time_offset = true;
  int time_offset_scans = 600;
};

/// Which factor types enter the graph (all on by default).
using FactorsConfig = FactorSwitches;

struct NoiseConfig {
  ImuNoise imu;
  /// Lidar odometry and loop covariances are the registration's inverse information times this.
  double lidar_covariance_scale = 10.0;
  /// After the final solve, estimate the lidar odometry and loop covariance scales (on top of
  /// lidar_covariance_scale) from the residuals, chi^2 / redundancy per type, re-solving after
  /// each of at most calibration_rounds rounds (KeyFrameGraph::CalibrateCovarianceScales).
  bool calibrate_lidar = true;
  /// With calibrate_lidar, the IMU and wheel covariance scales too, by the same rounds and guards.
  bool calibrate_imu_wheel = true;
  /// The calibration's gate drawn for each type's effective dimension (Satterthwaite) instead of
  /// its row count (KeyFrameGraphConfig::gate_effective_dimension).
  bool gate_effective_dimension = false;
  /// With calibrate_lidar, the lidar odometry's covariance calibrated per body axis (the variance
  /// each of dx, dy, dz, rx, ry, rz adds to the ones before it) instead of by one scale
  /// (KeyFrameGraphConfig::calibrate_lidar_axes).
  bool calibrate_lidar_axes = true;
  /// With calibrate_lidar and calibrate_imu_wheel, the encoder's three densities (forward speed,
  /// lateral, vertical) calibrated each on its own instead of the wheel factors' one scale
  /// (KeyFrameGraphConfig::calibrate_wheel_noise).
  bool calibrate_wheel_noise = true;
  /// Robust loss on every wheel factor, "huber" or "none", and its scale in units of the
  /// whitened residual (4: about the square root of chi-square's 99.9 % quantile with 3 degrees
  /// of freedom, the calibration's gate): a slip the encoder's white densities do not describe
  /// weighs linearly beyond it.
  std::string wheel_loss = "huber";
  double wheel_loss_scale = 4.0;
  /// The share f of each lidar odometry step's covariance C (registration x lidar_covariance_scale)
  /// that is the front end's own error of each key frame, white from key frame to key frame
  /// (lidar_jitter_factor.h): the steps keep (1 - f) C, each key frame's error gets a prior of
  /// f C / 2, so that a single step's total stays C. 0: the steps alone, with C.
  double lidar_jitter_share = 0.0;
  /// The same share per axis of the lidar frame, translation (x, y, z) and rotation (x, y, z):
  /// used when any of the six is not 0 (each then 0.01 .. 0.99, and lidar_jitter_share 0); the
  /// step keeps D_s C D_s, D_s = diag(sqrt(1 - f)), each key frame's error D_j C D_j / 2,
  /// D_j = diag(sqrt(f)). report.json's evaluation.odometry_error_growth measures them on a
  /// drive with a reference.
  Eigen::Vector3d lidar_jitter_share_xyz = Eigen::Vector3d::Zero();
  Eigen::Vector3d lidar_jitter_share_rxyz = Eigen::Vector3d::Zero();
  /// The six shares in use, [x y z rx ry rz], or all 0 when the lidar steps are white.
  Eigen::Matrix<double, 6, 1> LidarJitterShares() const;
  int calibration_rounds = 5;
  /// A factor type with fewer factors than this keeps its configured covariance (noted).
  int calibration_min_factors = 20;
  double prior_position_sigma_m = 0.1;
  double prior_rotation_sigma_deg = 1.0;
  double prior_speed_sigma_mps = 5.0;
  double prior_acc_bias_sigma = 0.1;    ///< [m/s^2]
  double prior_gyro_bias_sigma = 0.01;  ///< [rad/s]
  double wheel_speed = 0.05;            ///< forward-speed white noise [m/s/sqrt(Hz)]
  double wheel_lateral = 0.05;          ///< sideways slip [m/s/sqrt(Hz)]
  double wheel_vertical = 0.05;         ///< vertical motion [m/s/sqrt(Hz)]
  bool wheel_estimate_scale = true;
  /// true: the white-noise densities the log states for its sensors (a bag's IMU and odometry
  /// message covariances, SensorLog::stated_noise) replace acc_white, gyro_white and wheel_*.
  bool from_log = true;
  /// With from_log, when the log states IMU noise and has a standstill of at least 5 s (wheel
  /// speeds at rest): per-axis densities measured there (EstimateRestNoise) become
  /// imu.acc_white_xyz and imu.gyro_white_xyz.
  bool from_rest = true;
};

/// Key frames of a log without lidar (IMU + wheel, optionally GNSS): the first where both
/// streams begin, then one each keyframe_distance_m of encoder distance or, standing or slow,
/// each keyframe_interval_s.
struct MotionConfig {
  double keyframe_distance_m = 1.0;
  double keyframe_interval_s = 10.0;
};

struct BackendConfig {
  int optimize_every = 10;  ///< key frames between incremental optimizations
  int max_iterations = 50;
  /// Periodic solves move only the newest this-many key frames (older ones held), so their cost
  /// stays flat as the drive grows; 0: every solve is global.
  int window_keyframes = 200;
  /// After a loop closure that disagrees with the current estimate by more than
  /// global_loop_error_m, a global solve once this many key frames have passed since the last one
  /// (the final solve is always global). Loops that agree are solved in the window, against the
  /// older key frames held.
  int global_every_keyframes = 100;
  /// ... and once the graph has grown by this fraction of its size at the last global solve, so
  /// the global solves of a long drive add up to a few times the final one instead of growing
  /// with the square of its length.
  double global_growth = 0.5;
  double global_loop_error_m = 0.3;
  /// The back end runs on a thread of its own beside the front end, which keeps to one core
  /// while the back end is busy; false: in line, after each key frame (the same results).
  bool threaded = true;
};

struct LoopConfig {
  double search_radius_m = 10.0;
  double min_path_separation_m = 50.0;
  bool use_scan_context = true;
  /// Path driven after an accepted loop before the next search: on streets driven again and
  /// again every key frame would otherwise close a loop, each one a registration and an edge.
  double min_interval_m = 10.0;
  /// Robust loss on the loop factors: "cauchy", "gnc" (graduated non-convexity, loops gated at
  /// chi2_6(0.99) in their stated units), "huber" or "none".
  std::string loss = "cauchy";
};

/// Where GNSS factors come from. "log": the log's own fixes (a simulator's gnss/ folder, a bag's
/// NavSatFix), which must be independent of its ground truth; "truth": the ground-truth position
/// degraded to the figures below, for logs whose only GNSS is the reference itself (KITTI raw's
/// OXTS solution); "auto": "log" when the log has independent fixes, else "truth".
struct GnssDegradationConfig {
  std::string source = "auto";
  double rate_hz = 1.0;    ///< at most this many fixes per second, on key frames
  double sigma_h_m = 1.0;  ///< horizontal noise per axis
  double sigma_v_m = 2.0;  ///< vertical noise
  uint64_t seed = 1;
  /// > 0: only the fixes of the first use_until_s seconds after the first good fix (the rest
  /// measure the drift without GNSS); 0: every fix.
  double use_until_s = 0.0;
  /// Robust loss on every GNSS factor ("huber", "cauchy" or "none") and its scale in units of
  /// the whitened residual (fix covariance).
  std::string loss = "huber";
  double loss_scale = 2.8;
  /// The log's fixes: correlation time of their errors [s] (first-order Gauss-Markov); 14.4 s is
  /// what the Husky bag's fix residuals show (husky_bench). 0: white errors.
  double correlation_time_s = 14.4;
  /// With correlation_time_s > 0: the part of each fix's stated variance that is the slow
  /// error, estimated in the state (KeyFrameGraph::AddGnssWithError); the fix keeps the rest as
  /// white noise. 0.99: the Husky residuals' share (husky_bench: 1.02, clamped). 0: no error
  /// state, each fix's covariance scaled by GnssCorrelationScale instead.
  double correlated_fraction = 0.99;
  /// With the error state: the white and correlated variances and the correlation time
  /// estimated per run from the fix residuals of the final solve (backend/gnss_noise_estimate.h),
  /// each round solved again; a run with fewer than calibration_min_fixes GNSS factors, or one
  /// spanning less than five configured correlation times, or one without lidar odometry (or an
  /// external odometry) to hold the path between the fixes, keeps the configured split.
  bool calibrate_noise = true;
  int calibration_min_fixes = 100;
};

struct MapConfig {
  double voxel_m = 0.2;  ///< voxel of the map tiles (or of map.pcd when not tiled)
  /// true: map_tiles/tile_<ix>_<iy>.pcd at voxel_m plus map.pcd as an overview at
  /// overview_voxel_m, built tile by tile; false: one map.pcd at voxel_m.
  bool tiled = true;
  double tile_size_m = 100.0;  ///< a whole multiple of overview_voxel_m
  double overview_voxel_m = 0.5;
  /// Key-frame clouds resident in memory at most [MiB]; the rest wait in DIR/.clouds/.
  double cloud_memory_mib = 512.0;
};

/// The odometry factor of `fusemap run --odometry FILE`: the relative pose of the file's poses
/// between consecutive key frames, with these standard deviations per axis (lidar frame).
struct OdometryPriorConfig {
  double sigma_translation_m = 0.1;
  double sigma_rotation_deg = 1.0;
  /// With the odometry factor: each lidar odometry factor's step has the registered steps' mean
  /// disagreement with the prior's steps taken out, and their spread (mean d d^T) added to its
  /// covariance (LidarPriorSpread), so lidar steps that stray from the prior do not outweigh it.
  bool lidar_spread = true;
};

struct PipelineConfig {
  InputConfig input;
  ExtrinsicsConfig extrinsics;
  LidarConfig lidar;
  OdometryConfig odometry;
  FactorsConfig factors;
  NoiseConfig noise;
  BackendConfig backend;
  LoopConfig loop;
  GnssDegradationConfig gnss;
  MapConfig map;
  OdometryPriorConfig odometry_prior;
  MotionConfig motion;
  /// Throws ConfigError naming the first out-of-range field.
  void Validate() const;
};

/// YAML text over the defaults. Throws ConfigError on invalid YAML, unknown keys, wrong types
/// and out-of-range values (field = dotted path, e.g. `odometry.keyframe_distance_m`).
PipelineConfig ParsePipelineConfig(const std::string& yaml_text);
/// Same from a file; InputError when it cannot be read.
PipelineConfig LoadPipelineConfig(const std::string& path);
/// Every key as YAML that ParsePipelineConfig reads back to the same configuration.
std::string PipelineConfigToYaml(const PipelineConfig& config);

}  // namespace fusemap::pipeline
