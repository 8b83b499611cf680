// The lidar's clock against the IMU's, from the data alone: the offset d (lidar stamps minus the
// IMU's clock) and the gyro's bias b that make the gyro's rotation over each registered scan step,
// integrated over the step's stamps less d, agree best with the step's rotation from the lidar
// odometry (least squares over the 3 rotation components of every step, Gauss-Newton in (d, b),
// steps far off the rest left out). A lidar whose stamps run d ahead of the IMU sees each rate
// change d later: the gyro taken over the unshifted stamps is then off by the rate's change
// across the step times d, and that is what the estimate reads, so it needs turns that start and
// end (a straight drive or a constant turn leaves d unobservable, and the estimate says so).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "fusemap/core/sample_span.h"
#include "fusemap/core/types.h"

namespace fusemap::frontend {

/// A registered scan's body attitude R_w_b at its stamp (the lidar's clock).
struct StampedAttitude {
  int64_t t_ns = 0;
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();
};

struct TimeOffsetOptions {
  double max_offset_s = 0.05;   ///< the estimate is searched and kept within +- this
  double max_step_s = 0.5;      ///< longer steps (gaps) are left out
  int iterations = 10;          ///< Gauss-Newton iterations per pass
  double outlier_factor = 5.0;  ///< steps beyond this times the median residual are left out
  /// Significant: at least min_steps steps, sigma below max_sigma_s, |d| over 3 sigma and over
  /// min_offset_s. The floor: 1 ms moves a key frame by 1 cm at 10 m/s, and the estimate's own
  /// spread from 600 scans of a city drive is 0.7 ms, so a smaller offset is not worth a shift.
  int min_steps = 50;
  double max_sigma_s = 0.002;
  double min_offset_s = 0.001;
  /// Significant also needs the rate's change across the steps (rms) to be at least this many
  /// times what the gyro's noise alone gives (TimeOffsetEstimate::excitation; 1 for a rate that
  /// does not change; 2.8 over the first 600 scans of the demo's city drive).
  double min_excitation = 1.5;
};

struct TimeOffsetEstimate {
  double offset_s = 0.0;      ///< the estimate (0 when not significant)
  double raw_offset_s = 0.0;  ///< the least-squares value, significant or not
  double sigma_s = 0.0;       ///< its standard error from the residuals
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  int steps = 0;              ///< steps used
  int outliers = 0;           ///< steps left out
  double residual_rad = 0.0;  ///< rms of the used steps' rotation residuals (per component)
  /// Lag-one correlation of the residuals of consecutive steps (clamped to [0, 0.9]); sigma_s
  /// includes its variance inflation (1 + rho) / (1 - rho).
  double residual_correlation = 0.0;
  /// The rms change of the gyro's (5-sample averaged) rate across the steps over what its noise
  /// alone gives: near 1 when the rate does not change, and the offset is then not determined.
  double excitation = 0.0;
  bool significant = false;
  /// The least squares ran (enough steps covered by the IMU); the figures above are its.
  bool solved = false;
  /// Why not significant, one phrase ("" when significant).
  const char* reason = "";
};

/// Throws Error when fewer than 2 attitudes are given or they are not increasing in time. Steps
/// the IMU does not cover (with the offset's margin) are left out.
TimeOffsetEstimate EstimateTimeOffset(const std::vector<StampedAttitude>& attitudes,
                                      SampleSpan<ImuSample> imu,
                                      const TimeOffsetOptions& options = {});

}  // namespace fusemap::frontend
