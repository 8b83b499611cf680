#include "fusemap/core/so3.h"

#include <Eigen/SVD>
#include <cmath>

namespace fusemap::so3 {
namespace {
// Below this angle the closed forms lose digits to cancellation; the series are exact to
// double precision there (the first dropped term is ~theta^6 / 10^5).
constexpr double kSmallAngle = 1e-3;
}  // namespace

Matrix3d Exp(const Vector3d& phi) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Matrix3d K = Hat(phi);
  double a;  // sin(theta) / theta
  double b;  // (1 - cos(theta)) / theta^2
  if (theta < kSmallAngle) {
    a = 1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0;
    b = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0;
  } else {
    a = std::sin(theta) / theta;
    b = (1.0 - std::cos(theta)) / theta2;
  }
  return Matrix3d::Identity() + a * K + b * K * K;
}

Quaterniond ExpQ(const Vector3d& phi) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  double w;
  double s;  // sin(theta / 2) / theta
  if (theta < kSmallAngle) {
    w = 1.0 - theta2 / 8.0 + theta2 * theta2 / 384.0;
    s = 0.5 - theta2 / 48.0 + theta2 * theta2 / 3840.0;
  } else {
    w = std::cos(0.5 * theta);
    s = std::sin(0.5 * theta) / theta;
  }
  return Quaterniond(w, s * phi.x(), s * phi.y(), s * phi.z());
}

Vector3d LogQ(const Quaterniond& q_in) {
  const Quaterniond q = Canonical(q_in);
  const Vector3d v = q.vec();
  const double n = v.norm();
  const double w = q.w();
  if (n < kSmallAngle) {
    // theta = 2 atan(n / w); 2 atan(x) / n = (2 / w) (1 - x^2 / 3 + x^4 / 5) with x = n / w.
    const double x2 = (n * n) / (w * w);
    return (2.0 / w) * (1.0 - x2 / 3.0 + x2 * x2 / 5.0) * v;
  }
  // atan2 keeps full precision near theta = pi, where w -> 0.
  return (2.0 * std::atan2(n, w) / n) * v;
}

Vector3d Log(const Matrix3d& R) {
  // Eigen's matrix-to-quaternion conversion picks the largest diagonal pivot, so it stays
  // accurate at theta = pi where the trace formula for the angle is ill-conditioned.
  return LogQ(Quaterniond(R));
}

Matrix3d RightJacobian(const Vector3d& phi) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Matrix3d K = Hat(phi);
  double b;  // (1 - cos(theta)) / theta^2
  double c;  // (theta - sin(theta)) / theta^3
  if (theta < kSmallAngle) {
    b = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0;
    c = 1.0 / 6.0 - theta2 / 120.0 + theta2 * theta2 / 5040.0;
  } else {
    b = (1.0 - std::cos(theta)) / theta2;
    c = (theta - std::sin(theta)) / (theta2 * theta);
  }
  return Matrix3d::Identity() - b * K + c * K * K;
}

Matrix3d RightJacobianInverse(const Vector3d& phi) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Matrix3d K = Hat(phi);
  // d = 1 / theta^2 - (1 + cos(theta)) / (2 theta sin(theta)), written with the half angle
  // (1 + cos) / sin = cot(theta / 2) so that it stays finite at theta = pi (d = 1 / pi^2).
  double d;
  if (theta < kSmallAngle) {
    d = 1.0 / 12.0 + theta2 / 720.0 + theta2 * theta2 / 30240.0;
  } else {
    const double half = 0.5 * theta;
    d = 1.0 / theta2 - std::cos(half) / (2.0 * theta * std::sin(half));
  }
  return Matrix3d::Identity() + 0.5 * K + d * K * K;
}

void ExpWithRightJacobian(const Vector3d& phi, Quaterniond* q, Matrix3d* R, Matrix3d* Jr) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  double w, s, a, b,
      c;  // q = (w, s phi); a = sin/theta, b = (1 - cos)/theta^2, c = (theta - sin)/theta^3
  if (theta < kSmallAngle) {
    w = 1.0 - theta2 / 8.0 + theta2 * theta2 / 384.0;
    s = 0.5 - theta2 / 48.0 + theta2 * theta2 / 3840.0;
    a = 1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0;
    b = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0;
    c = 1.0 / 6.0 - theta2 / 120.0 + theta2 * theta2 / 5040.0;
  } else {
    const double sh = std::sin(0.5 * theta), ch = std::cos(0.5 * theta);
    const double sin_t = 2.0 * sh * ch, one_minus_cos = 2.0 * sh * sh;
    w = ch;
    s = sh / theta;
    a = sin_t / theta;
    b = one_minus_cos / theta2;
    c = (theta - sin_t) / (theta2 * theta);
  }
  *q = Quaterniond(w, s * phi.x(), s * phi.y(), s * phi.z());
  const Matrix3d K = Hat(phi);
  const Matrix3d K2 = K * K;
  if (R) *R = Matrix3d::Identity() + a * K + b * K2;
  *Jr = Matrix3d::Identity() - b * K + c * K2;
}

Matrix3d Orthonormalize(const Matrix3d& m) {
  Eigen::JacobiSVD<Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Matrix3d u = svd.matrixU();
  const Matrix3d& v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0.0) u.col(2) = -u.col(2);
  return u * v.transpose();
}

Eigen::Matrix<double, 4, 3> QuatRightPlusJacobian(const Quaterniond& q) {
  // q * [0.5 d, 1] = q + 0.5 * q * [d, 0]; the product's coefficients are linear in d.
  const double x = q.x(), y = q.y(), z = q.z(), w = q.w();
  Eigen::Matrix<double, 4, 3> J;
  J << w, -z, y,   //
      z, w, -x,    //
      -y, x, w,    //
      -x, -y, -z;  // rows: d x, d y, d z, d w
  return 0.5 * J;
}

}  // namespace fusemap::so3
