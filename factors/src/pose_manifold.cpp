#include "fusemap/factors/pose_manifold.h"

#include "fusemap/core/so3.h"

namespace fusemap {

bool PoseManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  Eigen::Map<const Eigen::Vector3d> p(x);
  Eigen::Map<const Eigen::Quaterniond> q(x + 3);
  Eigen::Map<const Eigen::Vector3d> dp(delta);
  Eigen::Map<const Eigen::Vector3d> dtheta(delta + 3);
  Eigen::Map<Eigen::Vector3d> p_out(x_plus_delta);
  Eigen::Map<Eigen::Quaterniond> q_out(x_plus_delta + 3);
  p_out = p + dp;
  q_out = (q * so3::ExpQ(dtheta)).normalized();
  return true;
}

bool PoseManifold::PlusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.topLeftCorner<3, 3>().setIdentity();
  J.bottomRightCorner<4, 3>() =
      so3::QuatRightPlusJacobian(Eigen::Quaterniond(x[6], x[3], x[4], x[5]));
  return true;
}

bool PoseManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  Eigen::Map<const Eigen::Quaterniond> qx(x + 3);
  Eigen::Map<const Eigen::Quaterniond> qy(y + 3);
  Eigen::Map<Eigen::Vector3d>{y_minus_x} =
      Eigen::Map<const Eigen::Vector3d>(y) - Eigen::Map<const Eigen::Vector3d>(x);
  Eigen::Map<Eigen::Vector3d>{y_minus_x + 3} = so3::LogQ(qx.conjugate() * qy);
  return true;
}

Eigen::Matrix<double, 6, 7, Eigen::RowMajor> PoseMinusJacobian(const double* x) {
  Eigen::Matrix<double, 6, 7, Eigen::RowMajor> M =
      Eigen::Matrix<double, 6, 7, Eigen::RowMajor>::Zero();
  M.topLeftCorner<3, 3>().setIdentity();
  // Columns of the quaternion plus Jacobian are orthogonal with norm 1/2 for a unit quaternion,
  // so 4 * P^T is its left inverse.
  M.bottomRightCorner<3, 4>() =
      4.0 * so3::QuatRightPlusJacobian(Eigen::Quaterniond(x[6], x[3], x[4], x[5])).transpose();
  return M;
}

bool PoseManifold::MinusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>>{jacobian} = PoseMinusJacobian(x);
  return true;
}

}  // namespace fusemap
