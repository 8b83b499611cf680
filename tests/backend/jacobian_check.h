// Analytic versus central-difference Jacobians of a Ceres cost function, both in the tangent space
// of each block: pose blocks are perturbed through RetractRight, other blocks additively.
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/factors/pose_manifold.h"
#include "test_support.h"

namespace fusemap::test {

struct BlockSpec {
  double* values;
  bool pose;  // 7-dim pose block with PoseManifold; otherwise Euclidean
};

inline Eigen::VectorXd EvaluateResidual(const ceres::CostFunction& f,
                                        const std::vector<double*>& params) {
  Eigen::VectorXd r(f.num_residuals());
  EXPECT_TRUE(f.Evaluate(params.data(), r.data(), nullptr));
  return r;
}

/// Tangent Jacobian of block b from the cost function's ambient Jacobian and PlusJacobian.
inline Eigen::MatrixXd AnalyticTangentJacobian(const ceres::CostFunction& f,
                                               const std::vector<BlockSpec>& blocks, size_t b) {
  std::vector<double*> params;
  for (const BlockSpec& s : blocks) params.push_back(s.values);
  const int m = f.num_residuals();
  std::vector<std::vector<double>> storage;
  std::vector<double*> jac;
  for (size_t k = 0; k < blocks.size(); ++k) {
    storage.emplace_back(static_cast<size_t>(m * f.parameter_block_sizes()[k]));
    jac.push_back(storage.back().data());
  }
  Eigen::VectorXd r(m);
  EXPECT_TRUE(f.Evaluate(params.data(), r.data(), jac.data()));
  const int n = f.parameter_block_sizes()[b];
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(
      jac[b], m, n);
  if (!blocks[b].pose) return J;
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
  PoseManifold().PlusJacobian(blocks[b].values, P.data());
  return J * P;
}

inline Eigen::MatrixXd NumericTangentJacobian(const ceres::CostFunction& f,
                                              const std::vector<BlockSpec>& blocks, size_t b) {
  const int n = blocks[b].pose ? 6 : f.parameter_block_sizes()[b];
  const std::vector<double> original(blocks[b].values,
                                     blocks[b].values + f.parameter_block_sizes()[b]);
  auto residual_at = [&](const Eigen::VectorXd& d) {
    std::vector<double> x = original;
    if (blocks[b].pose) {
      PoseToArray(RetractRight(PoseFromArray(original.data()), d), x.data());
    } else {
      for (int k = 0; k < n; ++k) x[k] += d[k];
    }
    std::vector<double*> params;
    for (size_t k = 0; k < blocks.size(); ++k)
      params.push_back(k == b ? x.data() : blocks[k].values);
    return EvaluateResidual(f, params);
  };
  return NumericJacobian(residual_at, n, 1e-6);
}

/// Max error over all blocks, relative to the largest entry of each numeric Jacobian.
inline double MaxJacobianError(const ceres::CostFunction& f, const std::vector<BlockSpec>& blocks) {
  double worst = 0.0;
  for (size_t b = 0; b < blocks.size(); ++b) {
    worst = std::max(worst, RelMaxError(AnalyticTangentJacobian(f, blocks, b),
                                        NumericTangentJacobian(f, blocks, b)));
  }
  return worst;
}

}  // namespace fusemap::test
