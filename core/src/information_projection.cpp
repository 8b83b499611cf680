#include "fusemap/core/information_projection.h"

#include <Eigen/Eigenvalues>
#include <algorithm>

namespace fusemap {

InformationCheck ProjectInformation(Matrix6d& information) {
  if (!information.allFinite()) return InformationCheck::kUnusable;
  if (IsPositiveDefinite<6>(information)) return InformationCheck::kPositiveDefinite;
  const Matrix6d symmetric = 0.5 * (information + information.transpose());
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(symmetric);
  if (eigen.info() != Eigen::Success) return InformationCheck::kUnusable;
  const Vector6d& lambda = eigen.eigenvalues();
  const double lambda_max = lambda.maxCoeff();
  if (!(lambda_max > 0.0)) return InformationCheck::kUnusable;
  const double floor = kInformationEigenvalueFloor * lambda_max;
  const Vector6d clamped = lambda.cwiseMax(floor);
  const Matrix6d& V = eigen.eigenvectors();
  information = V * clamped.asDiagonal() * V.transpose();
  information = 0.5 * (information + information.transpose());  // exactly symmetric
  return InformationCheck::kProjected;
}

}  // namespace fusemap
