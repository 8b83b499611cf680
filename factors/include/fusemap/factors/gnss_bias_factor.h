// GNSS fixes with their slow error in the state (docs/math.md, "The GNSS error state"): the error
// e_k of fix k is a first-order Gauss-Markov process per axis, carried by a 3-vector b_k beside
// the pose of the fix's key frame, so that only the white part of the error is left to the fix:
//
//   fix:    r = L_w (p_k + R_k p_b_a + b_k - p_n),        L_w^T L_w = cov_white^-1
//   link:   r = L_l (b_j - rho b_i),  rho = exp(-dt / tau), L_l^T L_l = (cov_bias (1 - rho^2))^-1
//   prior:  r = L_b b_k,                                    L_b^T L_b = cov_bias^-1
//
// The link is the exact transition density of the process between two fixes dt apart, the prior
// its stationary density; together they give the generalized least-squares answer for such
// errors. Parameter blocks: fix (pose 7, bias 3); link (bias_i 3, bias_j 3); prior (bias 3).
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

namespace fusemap {

class GnssBiasedPositionFactor final : public ceres::SizedCostFunction<3, 7, 3> {
 public:
  /// Throws NumericError when the covariance is not positive definite.
  GnssBiasedPositionFactor(const Eigen::Vector3d& p_n, const Eigen::Matrix3d& cov_white,
                           const Eigen::Vector3d& p_b_a);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Vector3d p_n_;
  Eigen::Vector3d p_b_a_;
  Eigen::Matrix3d sqrt_info_;
};

class GnssBiasLinkFactor final : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  /// rho = exp(-dt_s / tau_s); cov_bias: the process's stationary covariance at the later fix.
  /// Throws NumericError when dt_s or tau_s is not > 0 or the covariance is not positive definite.
  GnssBiasLinkFactor(double dt_s, double tau_s, const Eigen::Matrix3d& cov_bias);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  double rho() const { return rho_; }

 private:
  double rho_;
  Eigen::Matrix3d sqrt_info_;
};

class GnssBiasPriorFactor final : public ceres::SizedCostFunction<3, 3> {
 public:
  /// Throws NumericError when the covariance is not positive definite.
  explicit GnssBiasPriorFactor(const Eigen::Matrix3d& cov_bias);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Matrix3d sqrt_info_;
};

}  // namespace fusemap
