// The front end of a lidar run: the scans read ahead on a thread of their own, checked,
// deskewed and registered by the lidar odometry, and every key frame handed on with its cloud
// (in the run's cloud store), its IMU and wheel slices and the odometry since the one before.
#pragma once

#include <tbb/task_arena.h>

#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cloud_store.h"
#include "dataset.h"
#include "fusemap/core/error.h"
#include "fusemap/frontend/elevation.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/io/sensor_log.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "graph_session.h"
#include "odometry_prior.h"
#include "run_setup.h"

namespace fusemap::pipeline {

class ScanReader;

/// The lidar odometry's options from the run's configuration. odometry_factor: the graph takes
/// the prior's odometry factor, which alone places a key frame placed by the prior
/// (place_by_prior needs it).
frontend::OdometryOptions OdometryOptionsFrom(const OdometryConfig& c, const LidarConfig& lidar,
                                              DatasetKind kind, bool has_imu, const SE3& T_b_l,
                                              const OdometryPriorConfig& prior,
                                              bool odometry_factor);

class FrontEnd {
 public:
  /// The odometry starts at the body pose T_w_b0; clouds beyond map.cloud_memory_mib spill to
  /// out_dir/.clouds/. `has_imu`: the log's IMU feeds the odometry (odometry.use_imu_rotation)
  /// and is cut into the key frames' slices; `has_wheel`: so are its wheel speeds.
  FrontEnd(const PipelineConfig& config, const SensorLog& log, DatasetKind kind,
           const LidarRunInputs& inputs, const SE3& T_w_b0, const std::string& out_dir,
           bool has_imu, bool has_wheel);
  ~FrontEnd();
  FrontEnd(const FrontEnd&) = delete;
  FrontEnd& operator=(const FrontEnd&) = delete;

  size_t scans() const { return n_scans_; }  ///< input.max_scans, or the log's scans
  /// Scan i (called for i = 0, 1, ... in order): read, checked, registered; the key frame it
  /// made, if any. `back_end_busy`: keep the odometry's parallel loops on one core.
  std::optional<KeyFrameInput> Step(size_t i, bool back_end_busy);
  int keyframes() const { return static_cast<int>(keyframe_scan_.size()); }

  SharedCloudStore& clouds() { return *clouds_; }
  /// The loop closer's access to the store's records (SessionContext::cloud_points).
  std::function<frontend::SharedCloud(int k)> CloudSource();
  /// The odometry's body pose T_w_b of every scan it placed (odometry.tum).
  const std::vector<StampedPose>& odometry() const { return odom_traj_; }
  /// The lidar odometry's options as the run resolved them (the log's IMU, its kind).
  const frontend::OdometryOptions& options() const { return options_; }
  const std::vector<double>& seconds() const { return scan_s_; }                ///< per scan
  const std::vector<int>& keyframes_so_far() const { return scan_keyframes_; }  ///< per scan
  const std::vector<size_t>& keyframe_scans() const { return keyframe_scan_; }  ///< per key frame

  /// After the last scan: the note on the front end's skips (when any).
  void NoteSkips(RunResult* result) const;
  /// The error for a run that made fewer than two key frames, naming the skips.
  Error NothingToMap(int keyframes) const;
  /// The skip counts by reason, their notes, the segments and the recovered scans.
  void Summarize(RunResult* result) const;

 private:
  /// The key frame `step` made, its points (step.keyframe_points) moved into the store.
  KeyFrameInput MakeKeyFrame(frontend::OdometryStep&& step, size_t scan);

  const SensorLog& log_;
  const LidarRunInputs& inputs_;
  const SE3 T_l_b_;
  const size_t n_scans_;
  const bool has_imu_, has_wheel_;
  frontend::OdometryOptions options_;
  std::optional<frontend::ElevationEstimate> elevation_;  // lidar.estimate_elevation_offset
  std::unique_ptr<frontend::LidarOdometry> odometry_;
  std::unique_ptr<SharedCloudStore> clouds_;
  std::unique_ptr<ScanReader> reader_;
  // While the back end is busy on its thread, the front end keeps to one core (its parallel
  // loops in a one-slot arena); otherwise it has every core (see Step).
  tbb::task_arena one_core_{1};
  std::vector<StampedPose> odom_traj_;
  std::vector<double> scan_s_;
  std::vector<int> scan_keyframes_;
  std::vector<size_t> keyframe_scan_;  // the scan that made each key frame
  size_t odometry_from_ = 0;           // first odometry pose of the next key frame's slice
  int64_t prev_scan_ns_ = 0;           // the last scan the odometry took
  int64_t prev_keyframe_ns_ = 0;
  std::map<std::string, int> skip_count_;  // skipped scans by reason, and the first of each
  std::map<std::string, size_t> skip_first_;
  int skipped_ = 0;
  // With a prior: the registered steps' spread about the prior's steps, added to the lidar
  // factors' covariance (odometry_prior.widen_lidar) at the back end's covariance scale.
  bool widen_lidar_ = false;
  double lidar_covariance_scale_ = 1.0;
  LidarPriorSpread spread_;
  int not_widened_ = 0;                   // steps whose widening failed (noted by NoteSkips)
  std::optional<SE3> prior_at_keyframe_;  // the prior's pose of the last key frame's scan
};

}  // namespace fusemap::pipeline
