#include "fusemap/factors/gnss_factor.h"

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/factors/sqrt_information.h"

namespace fusemap {

double GnssCorrelationScale(double tau_s, double dt_s) {
  if (!std::isfinite(tau_s) || tau_s < 0.0) {
    throw NumericError("GNSS correlation time must be finite and >= 0, got " +
                       std::to_string(tau_s));
  }
  if (tau_s == 0.0 || !(dt_s > 0.0)) return 1.0;
  // (1 + rho) / (1 - rho) = coth(dt / (2 tau)); expm1 keeps it exact for dt << tau.
  const double one_minus_rho = -std::expm1(-dt_s / tau_s);
  return (2.0 - one_minus_rho) / one_minus_rho;
}

GnssPositionFactor::GnssPositionFactor(const Eigen::Vector3d& p_n, const Eigen::Matrix3d& cov_enu,
                                       const Eigen::Vector3d& p_b_a, ErrorState error)
    : p_n_(p_n),
      p_b_a_(p_b_a),
      sqrt_info_(SqrtInformationFromCovariance<3>(
          cov_enu, error == ErrorState::kInState ? "GNSS factor (white part)" : "GNSS factor")),
      error_(error) {
  set_num_residuals(3);
  mutable_parameter_block_sizes()->push_back(7);
  if (error_ == ErrorState::kInState) mutable_parameter_block_sizes()->push_back(3);
}

bool GnssPositionFactor::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q(parameters[0] + 3);
  const Eigen::Matrix3d R = q.toRotationMatrix();
  Eigen::Vector3d e = p + R * p_b_a_ - p_n_;
  if (has_error_block()) e += Eigen::Map<const Eigen::Vector3d>(parameters[1]);
  Eigen::Map<Eigen::Vector3d>{residuals} = sqrt_info_ * e;
  if (!jacobians) return true;
  if (jacobians[0]) {
    // d r/d dp = I, d r/d dtheta = -R [p_b_a]x  (R Exp(d) p_b_a ~= R p_b_a + R (d x p_b_a)).
    Eigen::Matrix<double, 3, 6> d_r_d_pose;
    d_r_d_pose.leftCols<3>().setIdentity();
    d_r_d_pose.rightCols<3>() = -R * so3::Hat(p_b_a_);
    AmbientFromTangent<3>(sqrt_info_ * d_r_d_pose, parameters[0], jacobians[0]);
  }
  if (has_error_block() && jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>{jacobians[1]} = sqrt_info_;
  }
  return true;
}

}  // namespace fusemap
