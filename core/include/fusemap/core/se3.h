// Rigid transforms T_a_b = (R_a_b, p_a_b): p_a = R_a_b * p_b + p_a_b. Tangent order [dp, dtheta]
// with the same right-perturbation retraction as the key-frame state (p + dp, R * Exp(dtheta)).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "fusemap/core/so3.h"

namespace fusemap {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct SE3 {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();

  SE3() = default;
  SE3(const Eigen::Quaterniond& q_in, const Eigen::Vector3d& p_in)
      : q(q_in.normalized()), p(p_in) {}
  SE3(const Eigen::Matrix3d& R, const Eigen::Vector3d& p_in)
      : q(Eigen::Quaterniond(R).normalized()), p(p_in) {}
  static SE3 Identity() { return {}; }
  /// From a 4x4 (or 3x4 top block) homogeneous matrix; the rotation is re-orthonormalized.
  static SE3 FromMatrix(const Eigen::Matrix4d& T);

  Eigen::Matrix3d R() const { return q.toRotationMatrix(); }
  Eigen::Matrix4d Matrix() const;
  SE3 Inverse() const { return {q.conjugate(), -(q.conjugate() * p)}; }
  SE3 operator*(const SE3& o) const { return {q * o.q, p + q * o.p}; }
  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return q * x + p; }
};

/// Decoupled log of a transform: [p, Log(R)] (the residual form of relative-pose factors).
inline Vector6d LogDecoupled(const SE3& T) {
  Vector6d r;
  r << T.p, so3::LogQ(T.q);
  return r;
}

/// The retraction on poses: (p + dp, R * Exp(dtheta)).
inline SE3 RetractRight(const SE3& T, const Vector6d& d) {
  return {T.q * so3::ExpQ(d.tail<3>()), T.p + d.head<3>()};
}

}  // namespace fusemap
