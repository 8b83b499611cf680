#include "fusemap/factors/imu_factor.h"

#include <Eigen/Cholesky>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/factors/pose_manifold.h"

namespace fusemap {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

Matrix15d SqrtInformation(const Matrix15d& covariance, const char* what) {
  if (!covariance.allFinite()) throw NumericError(std::string(what) + ": covariance is not finite");
  // Cholesky P = U^T U (U upper); L = U^-T (lower triangular) then satisfies L^T L = P^-1.
  // Working on P rather than P^-1 avoids forming an inverse of a matrix whose blocks span many
  // orders of magnitude.
  const Eigen::LLT<Matrix15d> llt(0.5 * (covariance + covariance.transpose()));
  if (llt.info() != Eigen::Success) {
    throw NumericError(std::string(what) + ": covariance is not positive definite");
  }
  const Matrix15d U = llt.matrixU();
  Matrix15d L = U.transpose().triangularView<Eigen::Lower>().solve(Matrix15d::Identity());
  return L;
}

ImuFactor::ImuFactor(std::shared_ptr<ImuPreintegration> preintegration)
    : pre_(std::move(preintegration)) {
  if (!pre_) throw Error("ImuFactor: null pre-integration");
  UpdateSqrtInformation();
}

void ImuFactor::UpdateSqrtInformation() {
  sqrt_info_ = SqrtInformation(pre_->covariance(), "IMU factor");
}

bool ImuFactor::RelinearizeIfNeeded(const double* speed_bias_i) {
  const Vector3d ba(speed_bias_i[3], speed_bias_i[4], speed_bias_i[5]);
  const Vector3d bg(speed_bias_i[6], speed_bias_i[7], speed_bias_i[8]);
  if (!pre_->ReintegrateIfNeeded(ba, bg)) return false;
  UpdateSqrtInformation();
  return true;
}

namespace {

// d r / d (dv_i, dba_i, dbg_i), unweighted.
Eigen::Matrix<double, 15, 9> SpeedBiasIJacobian(const ImuPreintegration& pre, const Matrix3d& Ri_T,
                                                const Matrix3d& Jr_inv, const Vector3d& r_theta,
                                                const Vector3d& phi, const Matrix3d& d_theta_d_bg) {
  const double dt = pre.dt();
  Eigen::Matrix<double, 15, 9> d_r_d_sb_i = Eigen::Matrix<double, 15, 9>::Zero();
  d_r_d_sb_i.block<3, 3>(es::kP, 0) = -Ri_T * dt;
  d_r_d_sb_i.block<3, 3>(es::kP, 3) = -pre.d_alpha_d_ba();
  d_r_d_sb_i.block<3, 3>(es::kP, 6) = -pre.d_alpha_d_bg();
  d_r_d_sb_i.block<3, 3>(es::kTheta, 6) = -Jr_inv *
                                          so3::ExpQ(r_theta).toRotationMatrix().transpose() *
                                          so3::RightJacobian(phi) * d_theta_d_bg;
  d_r_d_sb_i.block<3, 3>(es::kV, 0) = -Ri_T;
  d_r_d_sb_i.block<3, 3>(es::kV, 3) = -pre.d_beta_d_ba();
  d_r_d_sb_i.block<3, 3>(es::kV, 6) = -pre.d_beta_d_bg();
  d_r_d_sb_i.block<3, 3>(es::kBa, 3) = -Matrix3d::Identity();
  d_r_d_sb_i.block<3, 3>(es::kBg, 6) = -Matrix3d::Identity();
  return d_r_d_sb_i;
}

}  // namespace

bool ImuFactor::Evaluate(double const* const* parameters, double* residuals,
                         double** jacobians) const {
  const Vector3d p_i(parameters[0]);
  const Quaterniond q_i(parameters[0][6], parameters[0][3], parameters[0][4], parameters[0][5]);
  const Vector3d v_i(parameters[1]);
  const Vector3d ba_i(parameters[1] + 3);
  const Vector3d bg_i(parameters[1] + 6);
  const Vector3d p_j(parameters[2]);
  const Quaterniond q_j(parameters[2][6], parameters[2][3], parameters[2][4], parameters[2][5]);
  const Vector3d v_j(parameters[3]);
  const Vector3d ba_j(parameters[3] + 3);
  const Vector3d bg_j(parameters[3] + 6);

  const ImuPreintegration& pre = *pre_;
  const double dt = pre.dt();
  const Vector3d g = GravityW();
  const Vector3d dba = ba_i - pre.lin_ba();
  const Vector3d dbg = bg_i - pre.lin_bg();
  const Matrix3d d_theta_d_bg = pre.d_theta_d_bg();  // rotated back on each call: once here
  const Vector3d phi = d_theta_d_bg * dbg;
  const Quaterniond dq_hat = pre.delta_q() * so3::ExpQ(phi);
  const Vector3d alpha_hat = pre.alpha() + pre.d_alpha_d_ba() * dba + pre.d_alpha_d_bg() * dbg;
  const Vector3d beta_hat = pre.beta() + pre.d_beta_d_ba() * dba + pre.d_beta_d_bg() * dbg;

  const Matrix3d Ri_T = q_i.toRotationMatrix().transpose();
  const Vector3d dp_w = p_j - p_i - v_i * dt - 0.5 * g * dt * dt;
  const Vector3d dv_w = v_j - v_i - g * dt;
  const Vector3d dp_b = Ri_T * dp_w;
  const Vector3d dv_b = Ri_T * dv_w;
  const Quaterniond q_err = dq_hat.conjugate() * q_i.conjugate() * q_j;

  Vector15d r;
  r.segment<3>(es::kP) = dp_b - alpha_hat;
  r.segment<3>(es::kTheta) = so3::LogQ(q_err);
  r.segment<3>(es::kV) = dv_b - beta_hat;
  r.segment<3>(es::kBa) = ba_j - ba_i;
  r.segment<3>(es::kBg) = bg_j - bg_i;
  Eigen::Map<Vector15d>{residuals} = sqrt_info_ * r;
  if (!jacobians) return true;

  const Vector3d r_theta = r.segment<3>(es::kTheta);
  const Matrix3d Jr_inv = so3::RightJacobianInverse(r_theta);
  const Matrix3d Rj_T_Ri = q_j.toRotationMatrix().transpose() * Ri_T.transpose();

  if (jacobians[0]) {  // d r / d (dp_i, dtheta_i)
    Eigen::Matrix<double, 15, 6> d_r_d_pose_i = Eigen::Matrix<double, 15, 6>::Zero();
    d_r_d_pose_i.block<3, 3>(es::kP, 0) = -Ri_T;
    d_r_d_pose_i.block<3, 3>(es::kP, 3) = so3::Hat(dp_b);
    d_r_d_pose_i.block<3, 3>(es::kTheta, 3) = -Jr_inv * Rj_T_Ri;
    d_r_d_pose_i.block<3, 3>(es::kV, 3) = so3::Hat(dv_b);
    const Eigen::Matrix<double, 15, 6> weighted = sqrt_info_ * d_r_d_pose_i;
    AmbientFromTangent<15>(weighted, parameters[0], jacobians[0]);
  }
  if (jacobians[1]) {  // d r / d (dv_i, dba_i, dbg_i)
    const Eigen::Matrix<double, 15, 9> d_r_d_sb_i =
        SpeedBiasIJacobian(pre, Ri_T, Jr_inv, r_theta, phi, d_theta_d_bg);
    Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>>{jacobians[1]} =
        sqrt_info_ * d_r_d_sb_i;
  }
  if (jacobians[2]) {  // d r / d (dp_j, dtheta_j)
    Eigen::Matrix<double, 15, 6> d_r_d_pose_j = Eigen::Matrix<double, 15, 6>::Zero();
    d_r_d_pose_j.block<3, 3>(es::kP, 0) = Ri_T;
    d_r_d_pose_j.block<3, 3>(es::kTheta, 3) = Jr_inv;
    const Eigen::Matrix<double, 15, 6> weighted = sqrt_info_ * d_r_d_pose_j;
    AmbientFromTangent<15>(weighted, parameters[2], jacobians[2]);
  }
  if (jacobians[3]) {  // d r / d (dv_j, dba_j, dbg_j)
    Eigen::Matrix<double, 15, 9> d_r_d_sb_j = Eigen::Matrix<double, 15, 9>::Zero();
    d_r_d_sb_j.block<3, 3>(es::kV, 0) = Ri_T;
    d_r_d_sb_j.block<3, 3>(es::kBa, 3) = Matrix3d::Identity();
    d_r_d_sb_j.block<3, 3>(es::kBg, 6) = Matrix3d::Identity();
    Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>>{jacobians[3]} =
        sqrt_info_ * d_r_d_sb_j;
  }
  return true;
}

}  // namespace fusemap
