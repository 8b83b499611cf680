// GNSS position factor (docs/math.md, "Other factors"):
//
//   r = L * (p_i + R_i p_b_a - p_n),   L^T L = cov_enu^-1
//
// p_n is the antenna position measured in the local ENU frame n, which the key-frame states share
// as their world frame; p_b_a is the antenna lever arm in the body frame. Parameter block: pose
// (7).
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

namespace fusemap {

class GnssPositionFactor final : public ceres::SizedCostFunction<3, 7> {
 public:
  /// Throws NumericError when the covariance is not positive definite.
  GnssPositionFactor(const Eigen::Vector3d& p_n, const Eigen::Matrix3d& cov_enu,
                     const Eigen::Vector3d& p_b_a);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Vector3d p_n_;
  Eigen::Vector3d p_b_a_;
  Eigen::Matrix3d sqrt_info_;
};

}  // namespace fusemap
