#include "fusemap/factors/gnss_bias_factor.h"

#include <cmath>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/factors/sqrt_information.h"

namespace fusemap {

using RowMajor33 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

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
    : dt_s_(dt_s),
      sqrt_info_bias_(SqrtInformationFromCovariance<3>(cov_bias, "GNSS error link factor")) {
  SetCorrelationTime(tau_s);
}

void GnssBiasLinkFactor::SetCorrelationTime(double tau_s) {
  rho_ = CheckedRho(dt_s_, tau_s);
  // 1 - rho^2 through expm1: exact for dt << tau, where rho is within rounding of 1. The
  // transition covariance is (1 - rho^2) cov_bias, so its square-root information is
  // sqrt_info(cov_bias) / sqrt(1 - rho^2).
  const double one_minus_rho2 = -std::expm1(-2.0 * dt_s_ / tau_s);
  sqrt_info_ = sqrt_info_bias_ / std::sqrt(one_minus_rho2);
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
