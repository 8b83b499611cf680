// A whole simulated drive: the true trajectory and states at the IMU rate, the measured IMU,
// GNSS and wheel-speed streams, the world, and the lidar sweeps (ray-cast on demand, so a long
// drive is never held in memory whole).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"
#include "fusemap/sim/lidar.h"
#include "fusemap/sim/sim_config.h"
#include "fusemap/sim/trajectory.h"
#include "fusemap/sim/world.h"

namespace fusemap::sim {

/// A GNSS fix with what produced it.
struct SimGnssFix {
  GnssFix fix;                     ///< lat/lon/alt (antenna), cov_enu = diag(sh^2, sh^2, sv^2)
  Eigen::Vector3d p_w_a_measured;  ///< the same in the world (local ENU) frame
  Eigen::Vector3d p_w_a_true;
  Eigen::Vector3d multipath_m = Eigen::Vector3d::Zero();  ///< the multipath part of the error
  bool outlier = false;
};

/// Stamps of one lidar sweep (epoch ns, as written to the timestamps files: the lidar's clock,
/// true firing times + lidar.time_offset_s).
struct SweepTimes {
  int64_t t_start_ns = 0, t_ns = 0, t_end_ns = 0;
};

struct SimResult {
  SimConfig config;
  int64_t t0_ns = 0;  ///< epoch ns of trajectory time 0 (noon UTC of config.date)
  std::shared_ptr<const Trajectory> trajectory;
  std::shared_ptr<const World> world;
  SE3 T_b_l;
  LidarModel lidar;

  std::vector<NavState> truth;     ///< at every IMU stamp: p, q, v (world) and the true biases
  std::vector<ImuSample> imu;      ///< measured: true specific force / rate + bias + white noise
  std::vector<double> speed_true;  ///< true forward speed (body x) at every IMU stamp [m/s]
  std::vector<WheelSpeed> wheel;   ///< measured at every IMU stamp (written to OXTS `vf`)
  std::vector<SimGnssFix> gnss;
  std::vector<SweepTimes> sweeps;

  double route_length_m = 0.0;  ///< city drives: the lane path length; else the path length
  int repeated_streets = 0;     ///< city drives: streets driven more than once

  /// Ray-casts sweep k (deterministic for the seed; uses both cores).
  SimulatedScan Sweep(size_t k) const;
  /// Trajectory time [s] of an epoch stamp.
  double TrajTime(int64_t t_ns) const { return static_cast<double>(t_ns - t0_ns) * 1e-9; }
};

/// Simulates the drive of `config` (Validate()d first). The trajectory is the city drive unless
/// config.trajectory.from_file.file is set. Throws ConfigError / InputError / Error.
SimResult SimulateDrive(const SimConfig& config);

/// Epoch seconds of 00:00 UTC of a YYYY_MM_DD date.
int64_t EpochSecondsOfDate(const std::string& date);

}  // namespace fusemap::sim
