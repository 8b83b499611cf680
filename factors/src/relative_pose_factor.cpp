#include "fusemap/factors/relative_pose_factor.h"

#include "fusemap/core/so3.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/factors/sqrt_information.h"

namespace fusemap {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

Matrix6d AdjointDecoupled(const SE3& A) {
  // A (Exp(e_theta), e_p) A^-1 = (Exp(R_A e_theta), R_A e_p + [p_A]x R_A e_theta) to first order.
  const Matrix3d R = A.R();
  Matrix6d M = Matrix6d::Zero();
  M.topLeftCorner<3, 3>() = R;
  M.topRightCorner<3, 3>() = so3::Hat(A.p) * R;
  M.bottomRightCorner<3, 3>() = R;
  return M;
}

RelativePoseMeasurement RelativePoseMeasurement::FromLidar(const SE3& T_li_lj,
                                                           const Matrix6d& covariance_l,
                                                           const SE3& T_b_l) {
  const Matrix6d Ad = AdjointDecoupled(T_b_l);
  return {T_b_l * T_li_lj * T_b_l.Inverse(), Ad * covariance_l * Ad.transpose()};
}

RelativePoseFactor::RelativePoseFactor(const RelativePoseMeasurement& measurement)
    : RelativePoseFactor(measurement.T_i_j, SqrtInformationFromCovariance<6>(
                                                measurement.covariance, "relative-pose factor")) {}

RelativePoseFactor::RelativePoseFactor(const SE3& T_i_j, const Matrix6d& sqrt_information)
    : T_i_j_(T_i_j), R_z_T_(T_i_j.R().transpose()), sqrt_info_(sqrt_information) {}

Vector6d RelativePoseFactor::Error(const SE3& T_w_i, const SE3& T_w_j) const {
  return LogDecoupled(T_i_j_.Inverse() * T_w_i.Inverse() * T_w_j);
}

Vector6d RelativePoseFactor::Linearize(const Quaterniond& q_i, const Vector3d& p_i,
                                       const Quaterniond& q_j, const Vector3d& p_j,
                                       Matrix6d* d_r_d_i, Matrix6d* d_r_d_j) const {
  // E = Z^-1 T_i^-1 T_j = (R_Z^T R_i^T R_j, R_Z^T (R_i^T (p_j - p_i) - p_Z)).
  const Matrix3d Ri_T = q_i.toRotationMatrix().transpose();
  const Vector3d dp_i = Ri_T * (p_j - p_i);
  const Quaterniond q_e = T_i_j_.q.conjugate() * q_i.conjugate() * q_j;
  Vector6d r;
  r.head<3>() = R_z_T_ * (dp_i - T_i_j_.p);
  r.tail<3>() = so3::LogQ(q_e);
  if (!d_r_d_i && !d_r_d_j) return r;

  const Matrix3d Jr_inv = so3::RightJacobianInverse(r.tail<3>());
  if (d_r_d_i) {
    // d r_p/d dp_i = -R_Z^T R_i^T, d r_p/d dtheta_i = R_Z^T [R_i^T (p_j - p_i)]x,
    // d r_theta/d dtheta_i = -J_r^-1(r_theta) R_j^T R_i.
    d_r_d_i->setZero();
    d_r_d_i->topLeftCorner<3, 3>() = -R_z_T_ * Ri_T;
    d_r_d_i->topRightCorner<3, 3>() = R_z_T_ * so3::Hat(dp_i);
    d_r_d_i->bottomRightCorner<3, 3>() =
        -Jr_inv * q_j.toRotationMatrix().transpose() * Ri_T.transpose();
  }
  if (d_r_d_j) {
    // d r_p/d dp_j = R_Z^T R_i^T, d r_theta/d dtheta_j = J_r^-1(r_theta).
    d_r_d_j->setZero();
    d_r_d_j->topLeftCorner<3, 3>() = R_z_T_ * Ri_T;
    d_r_d_j->bottomRightCorner<3, 3>() = Jr_inv;
  }
  return r;
}

bool RelativePoseFactor::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  const Eigen::Map<const Vector3d> p_i(parameters[0]);
  const Eigen::Map<const Quaterniond> q_i(parameters[0] + 3);
  const Eigen::Map<const Vector3d> p_j(parameters[1]);
  const Eigen::Map<const Quaterniond> q_j(parameters[1] + 3);
  Matrix6d d_r_d_i, d_r_d_j;
  const bool want_i = jacobians && jacobians[0], want_j = jacobians && jacobians[1];
  const Vector6d r =
      Linearize(q_i, p_i, q_j, p_j, want_i ? &d_r_d_i : nullptr, want_j ? &d_r_d_j : nullptr);
  Eigen::Map<Vector6d>{residuals} = sqrt_info_ * r;
  if (want_i) AmbientFromTangent<6>(sqrt_info_ * d_r_d_i, parameters[0], jacobians[0]);
  if (want_j) AmbientFromTangent<6>(sqrt_info_ * d_r_d_j, parameters[1], jacobians[1]);
  return true;
}

}  // namespace fusemap
