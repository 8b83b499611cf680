// Given trajectories for the simulator: a pose file read into dense motion samples (world frame
// with the first pose at the origin, body = IMU frame, yaw unwrapped) to be smoothed into a C2
// Trajectory.
// The formats are read by io's readers (trajectory_io.h, kitti_odometry.h, kitti_oxts.h):
//   tum          `t x y z qx qy qz qw` per line, body frame, t in seconds; `#` comments.
//   kitti-poses  KITTI odometry `poses/NN.txt` (3x4 T_cam0_camk per line) with `times.txt` and
//                `calib.txt` (`Tr:` = T_cam0_velo); carried to the IMU frame with the simulated
//                T_b_l: T_b0_bk = T_c_b^-1 T_c0_ck T_c_b, T_c_b = Tr * T_l_b.
//   oxts         a KITTI `oxts/` folder (or a drive folder holding one): the packets' poses in
//                the local ENU frame of the first packet (OxtsPosesEnu).
#pragma once

#include <string>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/sim/sim_config.h"
#include "fusemap/sim/trajectory.h"

namespace fusemap::sim {

/// Reads config.trajectory.from_file; throws InputError naming the file and line on bad input.
/// `T_b_l` is used by kitti-poses. Samples are shifted to start at t = 0 and truncated to
/// max_duration_s when set.
std::vector<MotionSample> ReadTrajectoryFile(const FileTrajectoryConfig& config, const SE3& T_b_l);

}  // namespace fusemap::sim
