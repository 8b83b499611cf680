// GNSS position factor (docs/math.md, "Other factors" and "The GNSS error state"):
//
//   r = L * (p_i + R_i p_b_a [+ b_i] - p_n),   L^T L = cov^-1
//
// p_n is the antenna position measured in the local ENU frame n, which the key-frame states share
// as their world frame; p_b_a is the antenna lever arm in the body frame; b_i, when the factor is
// made with ErrorState::kInState, is the fix's slow error carried in the state
// (gnss_bias_factor.h), and cov is then the white part of the fix's covariance. Parameter blocks:
// pose (7) [, error (3)].
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>

namespace fusemap {

/// Covariance scale of a GNSS fix whose error is correlated with the previous used fix's as a
/// first-order Gauss-Markov process of correlation time tau_s, dt_s after it (docs/math.md,
/// "Correlated GNSS errors"): (1 + rho) / (1 - rho), rho = exp(-dt_s / tau_s). Weighed by it,
/// N fixes carry the information of the generalized least-squares mean of a constant under
/// such errors, 1 + (N - 1) (1 - rho) / (1 + rho) independent fixes, instead of N. The first fix
/// of a run (dt_s <= 0 means none before) and tau_s == 0 (white errors) give 1. Throws
/// NumericError when tau_s is negative or not finite.
double GnssCorrelationScale(double tau_s, double dt_s);

class GnssPositionFactor final : public ceres::CostFunction {
 public:
  enum class ErrorState { kNone, kInState };
  /// Throws NumericError when the covariance is not positive definite.
  GnssPositionFactor(const Eigen::Vector3d& p_n, const Eigen::Matrix3d& cov_enu,
                     const Eigen::Vector3d& p_b_a, ErrorState error = ErrorState::kNone);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  bool has_error_block() const { return error_ == ErrorState::kInState; }

 private:
  Eigen::Vector3d p_n_;
  Eigen::Vector3d p_b_a_;
  Eigen::Matrix3d sqrt_info_;
  ErrorState error_;
};

}  // namespace fusemap
