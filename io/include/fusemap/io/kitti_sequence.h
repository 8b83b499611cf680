// A KITTI odometry sequence folder, `sequences/NN/` of the odometry benchmark: `velodyne/*.bin`
// sweeps (frame-numbered, in that order), `times.txt` (seconds from the sequence start, one per
// sweep) and `calib.txt` (`Tr:` = T_cam0_velo). The ground truth `poses/NN.txt` two levels up
// (cam0 poses, one per sweep) is read when present and carried into the lidar frame:
//   T_l0_lk = Tr^-1 * T_c0_ck * Tr.
// The body frame of this input is the lidar frame (T_b_l = identity): there is no IMU.
#pragma once

#include <string>

#include "fusemap/io/sensor_log.h"

namespace fusemap {

/// The ground-truth file of a sequence folder: `<seq>/../../poses/<NN>.txt` (empty string when
/// the sequence folder's name is empty).
std::string KittiSequencePosesPath(const std::string& sequence_dir);

/// Reads the sequence folder. Scan stamps: times.txt's seconds as nanoseconds. Throws InputError
/// naming the file (and line) on a missing velodyne/, times.txt or calib.txt, a times.txt whose
/// count differs from the sweeps', a malformed or non-increasing stamp, a calib.txt without `Tr`,
/// a poses file whose count differs from the sweeps', or a pose that Tr carries beyond the double
/// range.
SensorLog ReadKittiOdometrySequence(const std::string& sequence_dir);

}  // namespace fusemap
