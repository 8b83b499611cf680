#include "fusemap/factors/g2o_se3_factor.h"

#include "fusemap/core/so3.h"
#include "fusemap/factors/pose_manifold.h"

namespace fusemap {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

G2oSe3Factor::G2oSe3Factor(const SE3& T_i_j, const Matrix6d& sqrt_information)
    : T_i_j_(T_i_j), R_z_T_(T_i_j.R().transpose()), sqrt_info_(sqrt_information) {}

Vector6d G2oSe3Factor::Error(const SE3& T_w_i, const SE3& T_w_j) const {
  const SE3 D = T_i_j_.Inverse() * T_w_i.Inverse() * T_w_j;
  const Quaterniond q = so3::Canonical(D.q);
  Vector6d e;
  e << D.p, q.vec();
  return e;
}

bool G2oSe3Factor::Evaluate(double const* const* parameters, double* residuals,
                            double** jacobians) const {
  const Eigen::Map<const Vector3d> p_i(parameters[0]);
  const Eigen::Map<const Quaterniond> q_i(parameters[0] + 3);
  const Eigen::Map<const Vector3d> p_j(parameters[1]);
  const Eigen::Map<const Quaterniond> q_j(parameters[1] + 3);

  const Matrix3d Ri_T = q_i.toRotationMatrix().transpose();
  const Vector3d dp_i = Ri_T * (p_j - p_i);
  // The blocks stay unit quaternions under PoseManifold; normalizing keeps e exact regardless.
  Quaterniond q_e = (T_i_j_.q.conjugate() * q_i.conjugate() * q_j).normalized();
  const double sign = q_e.w() < 0.0 ? -1.0 : 1.0;
  Vector6d e;
  e.head<3>() = R_z_T_ * (dp_i - T_i_j_.p);
  e.tail<3>() = sign * q_e.vec();
  Eigen::Map<Vector6d>{residuals} = sqrt_info_ * e;
  if (!jacobians) return true;

  // With u = vec(q_e), w = q_e.w, right perturbations q_j Exp(d) and q_i Exp(d):
  //   vec(q_e [d/2, 1])            = u + 1/2 (w I + [u]x) d
  //   vec([-R_Z^T d / 2, 1] q_e)   = u - 1/2 (w I - [u]x) R_Z^T d
  const Vector3d u = q_e.vec();
  const double w = q_e.w();
  const Matrix3d U = so3::Hat(u);
  if (jacobians[0]) {
    Matrix6d d_e_d_pose_i = Matrix6d::Zero();
    d_e_d_pose_i.topLeftCorner<3, 3>() = -R_z_T_ * Ri_T;
    d_e_d_pose_i.topRightCorner<3, 3>() = R_z_T_ * so3::Hat(dp_i);
    d_e_d_pose_i.bottomRightCorner<3, 3>() =
        (-0.5 * sign) * (w * Matrix3d::Identity() - U) * R_z_T_;
    AmbientFromTangent<6>(sqrt_info_ * d_e_d_pose_i, parameters[0], jacobians[0]);
  }
  if (jacobians[1]) {
    Matrix6d d_e_d_pose_j = Matrix6d::Zero();
    d_e_d_pose_j.topLeftCorner<3, 3>() = R_z_T_ * Ri_T;
    d_e_d_pose_j.bottomRightCorner<3, 3>() = (0.5 * sign) * (w * Matrix3d::Identity() + U);
    AmbientFromTangent<6>(sqrt_info_ * d_e_d_pose_j, parameters[1], jacobians[1]);
  }
  return true;
}

}  // namespace fusemap
