// The IMU check: pre-integrate the IMU between ground-truth states over fixed windows, using the
// ground-truth biases, and measure how far the pre-integrated motion is from the truth and how
// consistent the propagated covariance is (NEES). Helps choose IMU noise densities.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "fusemap/core/types.h"
#include "fusemap/preintegration/imu_noise.h"

namespace fusemap {

struct ImuCheckOptions {
  double window_s = 0.5;  ///< window length [s]; each window spans ground-truth states i..j
  ImuNoise noise;         ///< densities whose consistency is checked
};

struct ImuCheckWindow {
  int64_t t_i_ns = 0, t_j_ns = 0;
  double err_p = 0.0;          ///< |r_p| [m]
  double err_theta_deg = 0.0;  ///< |r_theta| [deg]
  double err_v = 0.0;          ///< |r_v| [m/s]
  double nees = 0.0;           ///< r^T P^-1 r of the 9-dim (p, theta, v) residual
};

struct Percentiles {
  double median = 0.0, p95 = 0.0, max = 0.0;
};

struct ImuCheckResult {
  std::vector<ImuCheckWindow> windows;
  Percentiles p, theta_deg, v;
  double mean_nees = 0.0;  ///< 9 when the densities are consistent
  /// Factor s for all densities that makes the mean NEES 9: sqrt(mean_nees / 9).
  double suggested_noise_scale = 1.0;
};

/// Runs the check. `imu` and `gt` must be strictly increasing in time (the readers check it).
/// Throws Error when no window fits inside the time the IMU covers.
ImuCheckResult RunImuCheck(const std::vector<ImuSample>& imu, const std::vector<NavState>& gt,
                           const ImuCheckOptions& options);

/// Median / 95th percentile (linear interpolation between order statistics) / max.
Percentiles ComputePercentiles(std::vector<double> values);

}  // namespace fusemap
