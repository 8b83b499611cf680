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
// errors. The fix is GnssPositionFactor with ErrorState::kInState (gnss_factor.h); parameter
// blocks: link (bias_i 3, bias_j 3); prior (bias 3). Both have their own factor type in the graph
// (kGnssError), so the fixes' chi^2 is reported apart from theirs.
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

namespace fusemap {

class GnssBiasLinkFactor final : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  /// rho = exp(-dt_s / tau_s); cov_bias: the process's stationary covariance at the later fix.
  /// Throws NumericError when dt_s or tau_s is not > 0 or the covariance is not positive definite.
  GnssBiasLinkFactor(double dt_s, double tau_s, const Eigen::Matrix3d& cov_bias);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  double rho() const { return rho_; }
  double dt_s() const { return dt_s_; }
  /// Re-weighs the link for another correlation time (the per-run GNSS noise estimate): rho and
  /// the transition covariance follow; cov_bias stays. Throws NumericError as the constructor.
  void SetCorrelationTime(double tau_s);

 private:
  double dt_s_;
  double rho_ = 0.0;
  Eigen::Matrix3d sqrt_info_bias_;  ///< of cov_bias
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
