// IMU white-noise densities measured at a standstill: the longest stretch in which every wheel
// speed is at rest gives, per axis of the IMU frame, the standard deviation of the gyro and the
// accelerometer samples about their mean, times the square root of the mean sample interval
// (the density of white noise sampled at that rate). The means are the gyro bias and the
// specific force at rest.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fusemap/core/types.h"

namespace fusemap {

struct RestNoise {
  bool found = false;  ///< false: no standstill of the required length
  int64_t t_start_ns = 0, t_end_ns = 0;
  size_t samples = 0;                                    ///< IMU samples used
  Eigen::Vector3d gyro_white = Eigen::Vector3d::Zero();  ///< [rad/s/sqrt(Hz)] per axis
  Eigen::Vector3d acc_white = Eigen::Vector3d::Zero();   ///< [m/s^2/sqrt(Hz)] per axis
  Eigen::Vector3d gyro_mean = Eigen::Vector3d::Zero();   ///< [rad/s]
  Eigen::Vector3d acc_mean = Eigen::Vector3d::Zero();    ///< [m/s^2]
};

struct RestNoiseOptions {
  double rest_speed_mps = 5e-3;  ///< |wheel speed| at or below this is at rest
  double min_rest_s = 5.0;       ///< shortest standstill used, after the trim below
  double trim_s = 0.5;           ///< left out at each end of the standstill (stopping, starting)
  size_t min_samples = 30;
};

/// The longest standstill's densities. Both streams strictly increasing in time. A density of 0
/// (a constant axis) is not a measurement: such a result is returned with found = false.
RestNoise EstimateRestNoise(const std::vector<ImuSample>& imu, const std::vector<WheelSpeed>& wheel,
                            const RestNoiseOptions& options = {});

}  // namespace fusemap
