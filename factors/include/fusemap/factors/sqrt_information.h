// Square-root information matrices for weighting residuals: L with L^T L = Omega (= P^-1).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/core/information_projection.h"

namespace fusemap {

/// L (upper triangular) with L^T L = information. Throws NumericError naming `what` when the
/// information is not finite or not symmetric positive definite.
template <int N>
Eigen::Matrix<double, N, N> SqrtInformationFromInformation(
    const Eigen::Matrix<double, N, N>& information, const std::string& what) {
  if (!information.allFinite()) throw NumericError(what + ": information matrix is not finite");
  const Eigen::LLT<Eigen::Matrix<double, N, N>> llt(0.5 * (information + information.transpose()));
  if (llt.info() != Eigen::Success) {
    throw NumericError(what + ": information matrix is not positive definite");
  }
  return llt.matrixU();
}

/// L (lower triangular) with L^T L = covariance^-1, computed without forming the inverse.
/// Throws NumericError naming `what` when the covariance is not finite or not positive definite.
template <int N>
Eigen::Matrix<double, N, N> SqrtInformationFromCovariance(
    const Eigen::Matrix<double, N, N>& covariance, const std::string& what) {
  if (!covariance.allFinite()) throw NumericError(what + ": covariance is not finite");
  const Eigen::LLT<Eigen::Matrix<double, N, N>> llt(0.5 * (covariance + covariance.transpose()));
  if (llt.info() != Eigen::Success) {
    throw NumericError(what + ": covariance is not positive definite");
  }
  // P = U^T U  =>  P^-1 = U^-1 U^-T, so L = U^-T satisfies L^T L = P^-1.
  const Eigen::Matrix<double, N, N> U = llt.matrixU();
  return U.transpose().template triangularView<Eigen::Lower>().solve(
      Eigen::Matrix<double, N, N>::Identity());
}

}  // namespace fusemap
