// Relative-pose factor between key frames i and j (docs/math.md, "Other factors"): lidar odometry
// and loop closures.
//
//   r = L * Log6(Z^-1 * T_i^-1 * T_j),   Log6(T) = [p, Log(R)]  (decoupled, tangent order [dp,
//   dtheta])
//
// over the body poses T_w_b. Z is the measured body-frame relative pose T_bi_bj; a measurement made
// in the lidar frame is carried to the body frame with FromLidar(). L^T L = Omega, the information
// of the measurement in the same [dp, dtheta] order. Parameter blocks: pose_i (7), pose_j (7).
#pragma once

#include <ceres/sized_cost_function.h>

#include "fusemap/core/se3.h"

namespace fusemap {

/// A relative-pose measurement Z = T_i_j with its covariance in [dp, dtheta] order (the error
/// e of Z_true = (R_Z Exp(e_theta), p_Z + R_Z e_p)).
struct RelativePoseMeasurement {
  SE3 T_i_j;
  Matrix6d covariance = Matrix6d::Identity();

  /// Carries a lidar-frame measurement T_li_lj to the body frame: T_bi_bj = T_b_l T_li_lj T_b_l^-1,
  /// covariance through the adjoint of T_b_l.
  static RelativePoseMeasurement FromLidar(const SE3& T_li_lj, const Matrix6d& covariance_l,
                                           const SE3& T_b_l);
};

class RelativePoseFactor final : public ceres::SizedCostFunction<6, 7, 7> {
 public:
  /// Throws NumericError when the covariance is not positive definite.
  explicit RelativePoseFactor(const RelativePoseMeasurement& measurement);
  RelativePoseFactor(const SE3& T_i_j, const Matrix6d& sqrt_information);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// The unweighted residual Log6(Z^-1 T_i^-1 T_j).
  Vector6d Error(const SE3& T_w_i, const SE3& T_w_j) const;

  /// The unweighted residual and, where asked for (non-null), its Jacobians with respect to the
  /// right tangent perturbations [dp, dtheta] of T_i and T_j (what Evaluate weighs and carries to
  /// the ambient space).
  Vector6d Linearize(const Eigen::Quaterniond& q_i, const Eigen::Vector3d& p_i,
                     const Eigen::Quaterniond& q_j, const Eigen::Vector3d& p_j, Matrix6d* d_r_d_i,
                     Matrix6d* d_r_d_j) const;

  const SE3& measurement() const { return T_i_j_; }
  const Matrix6d& sqrt_information() const { return sqrt_info_; }

 private:
  SE3 T_i_j_;
  Eigen::Matrix3d R_z_T_;  // R_Z^T, cached
  Matrix6d sqrt_info_;
};

/// The adjoint-like map of a transform A in [dp, dtheta] order: a right error E of X becomes the
/// right error Ad(A) E of A X A^-1 (to first order).
Matrix6d AdjointDecoupled(const SE3& A);

}  // namespace fusemap
