#include "fusemap/factors/lidar_jitter_factor.h"

#include "fusemap/core/so3.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/factors/sqrt_information.h"

namespace fusemap {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

JitteredPose::JitteredPose(const SE3& T, const Vector6d& e) {
  Quaterniond q_e;
  Matrix3d R_e, Jr;
  so3::ExpWithRightJacobian(e.tail<3>(), &q_e, &R_e, &Jr);
  B = SE3(T.q * q_e, T.p + T.q * e.head<3>());
  // The tangent of a pose is [dp, dtheta] with p + dp and R Exp(dtheta) (PoseManifold).
  // Perturbing T: B's position moves by dp - R [e_p]x dtheta, its rotation by R_e^T dtheta.
  // Perturbing e: B's position by R de_p, its rotation by J_r(e_theta) de_theta.
  const Matrix3d R = T.q.toRotationMatrix();
  d_B_d_T.setZero();
  d_B_d_T.topLeftCorner<3, 3>().setIdentity();
  d_B_d_T.topRightCorner<3, 3>() = -R * so3::Hat(e.head<3>());
  d_B_d_T.bottomRightCorner<3, 3>() = R_e.transpose();
  d_B_d_e.setZero();
  d_B_d_e.topLeftCorner<3, 3>() = R;
  d_B_d_e.bottomRightCorner<3, 3>() = Jr;
}

LidarJitterStepFactor::LidarJitterStepFactor(const RelativePoseMeasurement& step) : step_(step) {}

bool LidarJitterStepFactor::Evaluate(double const* const* parameters, double* residuals,
                                     double** jacobians) const {
  const auto pose = [](const double* x) {
    return SE3(Eigen::Map<const Quaterniond>(x + 3), Eigen::Map<const Vector3d>(x));
  };
  const JitteredPose bi(pose(parameters[0]), Eigen::Map<const Vector6d>(parameters[1]));
  const JitteredPose bj(pose(parameters[2]), Eigen::Map<const Vector6d>(parameters[3]));
  Matrix6d d_r_d_bi, d_r_d_bj;
  const bool want = jacobians != nullptr;
  const Vector6d r = step_.Linearize(bi.B.q, bi.B.p, bj.B.q, bj.B.p, want ? &d_r_d_bi : nullptr,
                                     want ? &d_r_d_bj : nullptr);
  const Matrix6d& L = step_.sqrt_information();
  Eigen::Map<Vector6d>{residuals} = L * r;
  if (!want) return true;
  if (jacobians[0]) AmbientFromTangent<6>(L * d_r_d_bi * bi.d_B_d_T, parameters[0], jacobians[0]);
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>{jacobians[1]} =
        L * d_r_d_bi * bi.d_B_d_e;
  }
  if (jacobians[2]) AmbientFromTangent<6>(L * d_r_d_bj * bj.d_B_d_T, parameters[2], jacobians[2]);
  if (jacobians[3]) {
    Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>{jacobians[3]} =
        L * d_r_d_bj * bj.d_B_d_e;
  }
  return true;
}

LidarJitterPriorFactor::LidarJitterPriorFactor(const Matrix6d& cov_jitter)
    : sqrt_info_(SqrtInformationFromCovariance<6>(cov_jitter, "lidar jitter prior")) {}

bool LidarJitterPriorFactor::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  const Eigen::Map<const Vector6d> e(parameters[0]);
  Eigen::Map<Vector6d>{residuals} = sqrt_info_ * e;
  if (jacobians && jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>{jacobians[0]} = sqrt_info_;
  }
  return true;
}

}  // namespace fusemap
