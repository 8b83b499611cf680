// The wheel-encoder + gyro pre-integration factor between key frames i and j (docs/math.md,
// "Wheel encoder + gyro pre-integration").
//
// Parameter blocks: pose_i [p, q xyzw] (7, PoseManifold), speed_bias_i [v, ba, bg] (9; only bg
// is used), pose_j (7), and with `estimate_scale` a fourth block, the encoder scale s (1 value,
// true speed = s * measured speed; keep it positive, e.g. with bounds).
//
// Residual, weighted by the square-root information of the matching block of the pre-integrated
// covariance:
//   kFull         L [r_p, r_theta] (6)   when no IMU factor covers the interval (wheel + gyro);
//   kPositionOnly L_pp r_p (3)           when an ImuFactor covers the same interval.
//
// Why kPositionOnly with the IMU: both factors integrate the same gyro samples, so a second r_theta
// would count the gyro's rotation twice (the key-frame rotations would look twice as certain as
// they are). A joint IMU + encoder pre-integration with the cross-covariance is exact but welds the
// two factors into one. Dropping r_theta removes the duplicated rotation; what stays shared is
// the gyro noise inside alpha (the path shape), which is small next to the encoder's own noise:
// the share of the gyro in P_pp is checked for a ground-vehicle configuration in
// tests/factors/odometer_factor_test.cpp (below 1%), so the marginal P_pp is used as is.
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <array>
#include <memory>

#include "fusemap/preintegration/odometer_preintegration.h"

namespace fusemap {

class OdometerFactor final : public ceres::CostFunction {
 public:
  enum class Mode { kFull, kPositionOnly };

  /// Shares ownership of the pre-integration. Throws NumericError when the covariance block in
  /// use is not positive definite.
  OdometerFactor(std::shared_ptr<OdometerPreintegration> preintegration, Mode mode,
                 bool estimate_scale);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// Re-integrates at bg of speed_bias_i (and the scale, when estimated, else the current one)
  /// when bg moved past the threshold; then refreshes the weight. Call between solves.
  bool RelinearizeIfNeeded(const double* speed_bias_i, const double* scale = nullptr);
  /// Re-integrates at the current linearisation point with the encoder's three densities
  /// (forward speed, lateral, vertical) scaled from the ones the factor was made with: each
  /// variance times scales[i] (finite, > 0; ConfigError otherwise). The gyro's densities stay:
  /// they are the IMU's too. Refreshes the weight.
  void SetEncoderNoiseScales(const std::array<double, 3>& scales);

  Mode mode() const { return mode_; }
  bool estimate_scale() const { return estimate_scale_; }
  const OdometerPreintegration& preintegration() const { return *pre_; }
  const Eigen::MatrixXd& sqrt_information() const { return sqrt_info_; }

 private:
  void UpdateSqrtInformation();

  std::shared_ptr<OdometerPreintegration> pre_;
  OdometerNoise made_with_;  ///< the densities before SetEncoderNoiseScales
  Mode mode_;
  bool estimate_scale_;
  Eigen::MatrixXd sqrt_info_;  ///< 6x6 or 3x3, lower triangular, L^T L = P^-1
};

}  // namespace fusemap
