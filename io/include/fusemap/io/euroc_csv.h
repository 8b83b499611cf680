// EuRoC MAV CSV files: the IMU (`imu0/data.csv`: t[ns], w xyz [rad/s], a xyz [m/s^2]) and the
// ground-truth states (`state_groundtruth_estimate0/data.csv`: t[ns], p, q (w x y z), v, b_g, b_a).
// Lines starting with '#' are comments; fields are comma-separated (spaces around them allowed).
#pragma once

#include <string>
#include <vector>

#include "fusemap/core/types.h"

namespace fusemap {

struct EurocReadOptions {
  /// A gap between consecutive IMU samples longer than this is an error [s]; <= 0 disables.
  double max_imu_gap_s = 0.1;
};

/// IMU samples in file order. Throws InputError naming the file and line for a wrong field count,
/// an unparsable or non-finite number, a sample beyond any IMU's range (|gyro| > 1e3 rad/s or
/// |acc| > 1e5 m/s^2 on an axis), a repeated or backward timestamp, or a gap past the limit.
std::vector<ImuSample> ReadEurocImu(const std::string& path, const EurocReadOptions& options = {});

/// Ground-truth states (p_w_b, q_w_b, v_w_b, biases), same checks as the IMU reader.
std::vector<NavState> ReadEurocGroundTruth(const std::string& path);

}  // namespace fusemap
