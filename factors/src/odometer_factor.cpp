#include "fusemap/factors/odometer_factor.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/factors/pose_manifold.h"

namespace fusemap {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

OdometerFactor::OdometerFactor(std::shared_ptr<OdometerPreintegration> preintegration, Mode mode,
                               bool estimate_scale)
    : pre_(std::move(preintegration)), mode_(mode), estimate_scale_(estimate_scale) {
  if (!pre_) throw Error("OdometerFactor: null pre-integration");
  made_with_ = pre_->noise();
  set_num_residuals(mode_ == Mode::kFull ? 6 : 3);
  mutable_parameter_block_sizes()->assign({7, 9, 7});
  if (estimate_scale_) mutable_parameter_block_sizes()->push_back(1);
  UpdateSqrtInformation();
}

void OdometerFactor::UpdateSqrtInformation() {
  const int n = num_residuals();
  const Eigen::MatrixXd P = pre_->covariance().topLeftCorner(n, n);
  if (!P.allFinite()) throw NumericError("odometer factor: covariance is not finite");
  // P = U^T U (U upper), L = U^-T: L^T L = P^-1 without forming the inverse.
  const Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (P + P.transpose()));
  if (llt.info() != Eigen::Success) {
    throw NumericError("odometer factor: covariance is not positive definite");
  }
  const Eigen::MatrixXd U = llt.matrixU();
  sqrt_info_ = U.transpose().triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(n, n));
}

bool OdometerFactor::RelinearizeIfNeeded(const double* speed_bias_i, const double* scale) {
  const Vector3d bg(speed_bias_i[6], speed_bias_i[7], speed_bias_i[8]);
  const double s = (estimate_scale_ && scale) ? *scale : pre_->lin_scale();
  if (!pre_->ReintegrateIfNeeded(bg, s)) return false;
  UpdateSqrtInformation();
  return true;
}

void OdometerFactor::SetEncoderNoiseScales(const std::array<double, 3>& scales) {
  for (size_t i = 0; i < scales.size(); ++i) {
    if (!(scales[i] > 0.0) || !std::isfinite(scales[i])) {
      throw ConfigError("encoder_noise_scales[" + std::to_string(i) + "]",
                        "must be finite and > 0, got " + std::to_string(scales[i]));
    }
  }
  OdometerNoise noise = made_with_;
  noise.speed *= std::sqrt(scales[0]);
  noise.lateral *= std::sqrt(scales[1]);
  noise.vertical *= std::sqrt(scales[2]);
  // A pre-integration of its own: the one given may be shared.
  pre_ = std::make_shared<OdometerPreintegration>(OdometerPreintegration::FromSamples(
      pre_->samples(), noise, pre_->T_b_o(), pre_->lin_bg(), pre_->lin_scale()));
  UpdateSqrtInformation();
}

bool OdometerFactor::Evaluate(double const* const* parameters, double* residuals,
                              double** jacobians) const {
  const Vector3d p_i(parameters[0]);
  const Quaterniond q_i(parameters[0][6], parameters[0][3], parameters[0][4], parameters[0][5]);
  const Vector3d bg_i(parameters[1] + 6);
  const Vector3d p_j(parameters[2]);
  const Quaterniond q_j(parameters[2][6], parameters[2][3], parameters[2][4], parameters[2][5]);
  const double scale = estimate_scale_ ? parameters[3][0] : pre_->lin_scale();

  const OdometerPreintegration& pre = *pre_;
  const Vector3d dbg = bg_i - pre.lin_bg();
  const Vector3d phi = pre.d_theta_d_bg() * dbg;
  const Matrix3d Ri_T = q_i.toRotationMatrix().transpose();
  const Vector3d dp_b = Ri_T * (p_j - p_i);
  const int n = num_residuals();

  Eigen::Matrix<double, 6, 1> r;
  r.head<3>() = dp_b - pre.CorrectedAlpha(bg_i, scale);
  r.tail<3>().setZero();
  Vector3d r_theta = Vector3d::Zero();
  if (mode_ == Mode::kFull) {
    const Quaterniond dq_hat = pre.delta_q() * so3::ExpQ(phi);
    r_theta = so3::LogQ(dq_hat.conjugate() * q_i.conjugate() * q_j);
    r.tail<3>() = r_theta;
  }
  Eigen::Map<Eigen::VectorXd>{residuals, n} = sqrt_info_ * r.head(n);
  if (!jacobians) return true;

  Matrix3d Jr_inv = Matrix3d::Identity();
  if (mode_ == Mode::kFull) Jr_inv = so3::RightJacobianInverse(r_theta);
  using Mat6x6 = Eigen::Matrix<double, 6, 6>;

  if (jacobians[0]) {  // d r / d (dp_i, dtheta_i)
    Mat6x6 d_r_d_pose_i = Mat6x6::Zero();
    d_r_d_pose_i.block<3, 3>(0, 0) = -Ri_T;
    d_r_d_pose_i.block<3, 3>(0, 3) = so3::Hat(dp_b);
    d_r_d_pose_i.block<3, 3>(3, 3) =
        -Jr_inv * q_j.toRotationMatrix().transpose() * Ri_T.transpose();
    if (n == 6) {
      AmbientFromTangent<6>(Mat6x6(sqrt_info_ * d_r_d_pose_i), parameters[0], jacobians[0]);
    } else {
      const Eigen::Matrix<double, 3, 6> w = sqrt_info_ * d_r_d_pose_i.topRows<3>();
      AmbientFromTangent<3>(w, parameters[0], jacobians[0]);
    }
  }
  if (jacobians[1]) {  // d r / d (dv_i, dba_i, dbg_i): only bg enters
    Eigen::Matrix<double, 6, 9> d_r_d_sb_i = Eigen::Matrix<double, 6, 9>::Zero();
    d_r_d_sb_i.block<3, 3>(0, 6) = -pre.d_alpha_d_bg();
    d_r_d_sb_i.block<3, 3>(3, 6) = -Jr_inv * so3::ExpQ(r_theta).toRotationMatrix().transpose() *
                                   so3::RightJacobian(phi) * pre.d_theta_d_bg();
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 9, Eigen::RowMajor>>{jacobians[1], n, 9} =
        sqrt_info_ * d_r_d_sb_i.topRows(n);
  }
  if (jacobians[2]) {  // d r / d (dp_j, dtheta_j)
    Mat6x6 d_r_d_pose_j = Mat6x6::Zero();
    d_r_d_pose_j.block<3, 3>(0, 0) = Ri_T;
    d_r_d_pose_j.block<3, 3>(3, 3) = Jr_inv;
    if (n == 6) {
      AmbientFromTangent<6>(Mat6x6(sqrt_info_ * d_r_d_pose_j), parameters[2], jacobians[2]);
    } else {
      const Eigen::Matrix<double, 3, 6> w = sqrt_info_ * d_r_d_pose_j.topRows<3>();
      AmbientFromTangent<3>(w, parameters[2], jacobians[2]);
    }
  }
  if (estimate_scale_ && jacobians[3]) {  // d r / d s (alpha is affine in s)
    Eigen::Matrix<double, 6, 1> d_r_d_s = Eigen::Matrix<double, 6, 1>::Zero();
    d_r_d_s.head<3>() = -pre.d_alpha_d_scale();
    Eigen::Map<Eigen::VectorXd>{jacobians[3], n} = sqrt_info_ * d_r_d_s.head(n);
  }
  return true;
}

}  // namespace fusemap
