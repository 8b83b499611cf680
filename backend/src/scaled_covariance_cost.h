// A cost function whose covariance is its inner function's times a scale the graph owns: the
// whitened residual and its Jacobians are divided by sqrt(scale), so a robust loss on top sees
// the residual of the scaled covariance. With row scales (one per residual row, also the
// graph's), row r is divided by sqrt(scale * row_scale[r]) instead. The scale can change between
// solves (the graph's covariance calibration); a Ceres problem and SparseLm holding this function
// see the new value at their next evaluation.
#pragma once

#include <ceres/cost_function.h>

#include <cmath>
#include <memory>

namespace fusemap {

class ScaledCovarianceCost final : public ceres::CostFunction {
 public:
  ScaledCovarianceCost(std::unique_ptr<ceres::CostFunction> inner, const double* scale,
                       const double* row_scale = nullptr)
      : inner_(std::move(inner)), scale_(scale), row_scale_(row_scale) {
    set_num_residuals(inner_->num_residuals());
    *mutable_parameter_block_sizes() = inner_->parameter_block_sizes();
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    if (!inner_->Evaluate(parameters, residuals, jacobians)) return false;
    const int m = num_residuals();
    bool scaled = *scale_ != 1.0;
    for (int r = 0; row_scale_ != nullptr && r < m && !scaled; ++r) scaled = row_scale_[r] != 1.0;
    if (!scaled) return true;
    const std::vector<int32_t>& sizes = parameter_block_sizes();
    for (int r = 0; r < m; ++r) {
      const double w = 1.0 / std::sqrt(*scale_ * (row_scale_ != nullptr ? row_scale_[r] : 1.0));
      residuals[r] *= w;
      if (jacobians == nullptr) continue;
      for (size_t b = 0; b < sizes.size(); ++b) {
        if (jacobians[b] == nullptr) continue;
        // Row-major: row r of block b is its sizes[b] entries from r * sizes[b].
        for (int n = 0; n < sizes[b]; ++n) jacobians[b][r * sizes[b] + n] *= w;
      }
    }
    return true;
  }

  const ceres::CostFunction& inner() const { return *inner_; }
  ceres::CostFunction& mutable_inner() { return *inner_; }

 private:
  std::unique_ptr<ceres::CostFunction> inner_;
  const double* scale_;
  const double* row_scale_;  // nullptr: none
};

}  // namespace fusemap
