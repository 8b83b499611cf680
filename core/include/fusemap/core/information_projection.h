// Information matrices that are not positive definite (as published in some pose-graph data sets,
// e.g. cubicle) made usable: the symmetric part is projected onto the positive definite cone by
// clamping its eigenvalues at a floor relative to the largest one,
//   lambda_i' = max(lambda_i, kInformationEigenvalueFloor * lambda_max),
// which is the nearest matrix (Frobenius norm) whose eigenvalues are at least that floor.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "fusemap/core/se3.h"

namespace fusemap {

/// True when m is finite and its symmetric part is positive definite (a Cholesky factorization
/// succeeds).
template <int N>
bool IsPositiveDefinite(const Eigen::Matrix<double, N, N>& m) {
  if (!m.allFinite()) return false;
  const Eigen::LLT<Eigen::Matrix<double, N, N>> llt(0.5 * (m + m.transpose()));
  return llt.info() == Eigen::Success;
}

/// The relative eigenvalue floor of ProjectInformation.
constexpr double kInformationEigenvalueFloor = 1e-6;

enum class InformationCheck {
  kPositiveDefinite,  ///< left as it was
  kProjected,         ///< not positive definite: replaced by its projection
  kUnusable,          ///< not finite, or no positive eigenvalue: nothing to project onto
};

/// Leaves a positive definite `information` alone; otherwise replaces it by the projection above
/// (kProjected) or, when it has no positive eigenvalue or is not finite, leaves it unchanged and
/// returns kUnusable.
InformationCheck ProjectInformation(Matrix6d& information);

}  // namespace fusemap
