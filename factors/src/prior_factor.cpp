#include "fusemap/factors/prior_factor.h"

#include "fusemap/core/so3.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/factors/sqrt_information.h"

namespace fusemap {

PosePriorFactor::PosePriorFactor(const SE3& T_w_b, const Matrix6d& covariance)
    : T0_(T_w_b),
      R0_T_(T_w_b.R().transpose()),
      sqrt_info_(SqrtInformationFromCovariance<6>(covariance, "pose prior")) {}

bool PosePriorFactor::Evaluate(double const* const* parameters, double* residuals,
                               double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q(parameters[0] + 3);
  Vector6d r;
  r.head<3>() = R0_T_ * (p - T0_.p);
  r.tail<3>() = so3::LogQ(T0_.q.conjugate() * q);
  Eigen::Map<Vector6d>{residuals} = sqrt_info_ * r;
  if (jacobians && jacobians[0]) {
    Matrix6d d_r_d_pose = Matrix6d::Zero();
    d_r_d_pose.topLeftCorner<3, 3>() = R0_T_;
    d_r_d_pose.bottomRightCorner<3, 3>() = so3::RightJacobianInverse(r.tail<3>());
    AmbientFromTangent<6>(sqrt_info_ * d_r_d_pose, parameters[0], jacobians[0]);
  }
  return true;
}

SpeedBiasPriorFactor::SpeedBiasPriorFactor(const Vector9d& speed_bias, const Matrix9d& covariance)
    : x0_(speed_bias),
      sqrt_info_(SqrtInformationFromCovariance<9>(covariance, "speed-bias prior")) {}

bool SpeedBiasPriorFactor::Evaluate(double const* const* parameters, double* residuals,
                                    double** jacobians) const {
  const Eigen::Map<const Vector9d> x(parameters[0]);
  Eigen::Map<Vector9d>{residuals} = sqrt_info_ * (x - x0_);
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 9, 9, Eigen::RowMajor>>{jacobians[0]} = sqrt_info_;
  }
  return true;
}

}  // namespace fusemap
