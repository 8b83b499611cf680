// A cost function whose covariance is its inner function's times a scale the graph owns: the
// whitened residual and its Jacobians are divided by sqrt(scale), so a robust loss on top sees
// the residual of the scaled covariance. The scale can change between solves (the graph's
// covariance calibration); a Ceres problem and SparseLm holding this function see the new value
// at their next evaluation.
#pragma once

#include <ceres/cost_function.h>

#include <cmath>
#include <memory>

namespace fusemap {

class ScaledCovarianceCost final : public ceres::CostFunction {
 public:
  ScaledCovarianceCost(std::unique_ptr<ceres::CostFunction> inner, const double* scale)
      : inner_(std::move(inner)), scale_(scale) {
    set_num_residuals(inner_->num_residuals());
    *mutable_parameter_block_sizes() = inner_->parameter_block_sizes();
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    if (!inner_->Evaluate(parameters, residuals, jacobians)) return false;
    if (*scale_ == 1.0) return true;
    const double w = 1.0 / std::sqrt(*scale_);
    const int m = num_residuals();
    for (int r = 0; r < m; ++r) residuals[r] *= w;
    if (jacobians == nullptr) return true;
    const std::vector<int32_t>& sizes = parameter_block_sizes();
    for (size_t b = 0; b < sizes.size(); ++b) {
      if (jacobians[b] == nullptr) continue;
      for (int n = 0; n < m * sizes[b]; ++n) jacobians[b][n] *= w;
    }
    return true;
  }

  const ceres::CostFunction& inner() const { return *inner_; }
  ceres::CostFunction& mutable_inner() { return *inner_; }

 private:
  std::unique_ptr<ceres::CostFunction> inner_;
  const double* scale_;
};

}  // namespace fusemap
