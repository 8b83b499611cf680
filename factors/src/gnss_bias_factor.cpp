#include "fusemap/factors/gnss_bias_factor.h"

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/factors/sqrt_information.h"

namespace fusemap {

using RowMajor33 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

GnssBiasedPositionFactor::GnssBiasedPositionFactor(const Eigen::Vector3d& p_n,
                                                   const Eigen::Matrix3d& cov_white,
                                                   const Eigen::Vector3d& p_b_a)
    : p_n_(p_n),
      p_b_a_(p_b_a),
      sqrt_info_(SqrtInformationFromCovariance<3>(cov_white, "GNSS factor (white part)")) {}

bool GnssBiasedPositionFactor::Evaluate(double const* const* parameters, double* residuals,
                                        double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q(parameters[0] + 3);
  const Eigen::Map<const Eigen::Vector3d> b(parameters[1]);
  const Eigen::Matrix3d R = q.toRotationMatrix();
  Eigen::Map<Eigen::Vector3d>{residuals} = sqrt_info_ * (p + R * p_b_a_ + b - p_n_);
  if (!jacobians) return true;
  if (jacobians[0]) {
    // As GnssPositionFactor: d/d dp = I, d/d dtheta = -R [p_b_a]x.
    Eigen::Matrix<double, 3, 6> d_r_d_pose;
    d_r_d_pose.leftCols<3>().setIdentity();
    d_r_d_pose.rightCols<3>() = -R * so3::Hat(p_b_a_);
    AmbientFromTangent<3>(sqrt_info_ * d_r_d_pose, parameters[0], jacobians[0]);
  }
  if (jacobians[1]) Eigen::Map<RowMajor33>{jacobians[1]} = sqrt_info_;
  return true;
}

namespace {

double CheckedRho(double dt_s, double tau_s) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s) || !(tau_s > 0.0) || !std::isfinite(tau_s)) {
    throw NumericError("GNSS error link: needs dt > 0 and tau > 0, got dt " + std::to_string(dt_s) +
                       " s, tau " + std::to_string(tau_s) + " s");
  }
  return std::exp(-dt_s / tau_s);
}

}  // namespace

GnssBiasLinkFactor::GnssBiasLinkFactor(double dt_s, double tau_s, const Eigen::Matrix3d& cov_bias)
    : rho_(CheckedRho(dt_s, tau_s)) {
  // 1 - rho^2 through expm1: exact for dt << tau, where rho is within rounding of 1.
  const double one_minus_rho2 = -std::expm1(-2.0 * dt_s / tau_s);
  sqrt_info_ =
      SqrtInformationFromCovariance<3>(one_minus_rho2 * cov_bias, "GNSS error link factor");
}

bool GnssBiasLinkFactor::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> bi(parameters[0]);
  const Eigen::Map<const Eigen::Vector3d> bj(parameters[1]);
  Eigen::Map<Eigen::Vector3d>{residuals} = sqrt_info_ * (bj - rho_ * bi);
  if (!jacobians) return true;
  if (jacobians[0]) Eigen::Map<RowMajor33>{jacobians[0]} = -rho_ * sqrt_info_;
  if (jacobians[1]) Eigen::Map<RowMajor33>{jacobians[1]} = sqrt_info_;
  return true;
}

GnssBiasPriorFactor::GnssBiasPriorFactor(const Eigen::Matrix3d& cov_bias)
    : sqrt_info_(SqrtInformationFromCovariance<3>(cov_bias, "GNSS error prior factor")) {}

bool GnssBiasPriorFactor::Evaluate(double const* const* parameters, double* residuals,
                                   double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> b(parameters[0]);
  Eigen::Map<Eigen::Vector3d>{residuals} = sqrt_info_ * b;
  if (jacobians && jacobians[0]) Eigen::Map<RowMajor33>{jacobians[0]} = sqrt_info_;
  return true;
}

}  // namespace fusemap
