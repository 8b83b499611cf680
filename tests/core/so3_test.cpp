#include "fusemap/core/so3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fusemap/core/se3.h"
#include "test_support.h"

namespace fusemap {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using test::NumericJacobian;
using test::RelMaxError;

std::vector<Vector3d> TestAngles() {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Vector3d> out;
  for (double mag :
       {0.0, 1e-12, 1e-8, 1e-5, 9.9e-4, 1.01e-3, 0.1, 1.0, 2.5, M_PI - 1e-3, M_PI - 1e-7}) {
    for (int k = 0; k < 5; ++k) {
      Vector3d axis(n(rng), n(rng), n(rng));
      out.push_back(mag * axis.normalized());
    }
  }
  return out;
}

TEST(So3, HatVeeAndCrossProduct) {
  const Vector3d a(0.3, -1.2, 2.0), b(-0.7, 0.4, 1.1);
  EXPECT_LT((so3::Hat(a) * b - a.cross(b)).norm(), 1e-15);
  EXPECT_LT((so3::Vee(so3::Hat(a)) - a).norm(), 1e-15);
}

TEST(So3, ExpMatchesEigenAngleAxisAndQuaternion) {
  for (const Vector3d& phi : TestAngles()) {
    const double theta = phi.norm();
    const Matrix3d ref =
        theta > 0 ? Eigen::AngleAxisd(theta, phi / theta).toRotationMatrix() : Matrix3d::Identity();
    EXPECT_LT((so3::Exp(phi) - ref).cwiseAbs().maxCoeff(), 1e-14) << phi.transpose();
    EXPECT_LT((so3::ExpQ(phi).toRotationMatrix() - ref).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_NEAR(so3::ExpQ(phi).norm(), 1.0, 1e-15);
  }
}

TEST(So3, ExpWithRightJacobianAgreesWithTheSeparateFunctions) {
  for (const Vector3d& phi : TestAngles()) {
    Eigen::Quaterniond q;
    Matrix3d R, Jr;
    so3::ExpWithRightJacobian(phi, &q, &R, &Jr);
    EXPECT_LT((q.coeffs() - so3::ExpQ(phi).coeffs()).norm(), 1e-15) << phi.transpose();
    // The half-angle forms avoid the 1 - cos cancellation of the separate functions, so they
    // differ from them by up to ~1e-13 just above the series threshold.
    EXPECT_LT((R - so3::Exp(phi)).cwiseAbs().maxCoeff(), 1e-12) << phi.transpose();
    EXPECT_LT((Jr - so3::RightJacobian(phi)).cwiseAbs().maxCoeff(), 1e-12) << phi.transpose();
    Matrix3d Jr_only;
    so3::ExpWithRightJacobian(phi, &q, nullptr, &Jr_only);
    EXPECT_EQ(Jr_only, Jr);
  }
}

TEST(So3, LogInvertsExpEverywhereUpToPi) {
  for (const Vector3d& phi : TestAngles()) {
    const Vector3d back = so3::Log(so3::Exp(phi));
    EXPECT_LT((back - phi).norm(), 1e-9 + 1e-12 * phi.norm()) << phi.transpose();
    EXPECT_LT((so3::LogQ(so3::ExpQ(phi)) - phi).norm(), 1e-12) << phi.transpose();
  }
}

TEST(So3, LogAtExactlyPiReturnsAngleAboutTheRightAxis) {
  for (const Vector3d& axis :
       {Vector3d(1, 0, 0), Vector3d(0, 1, 0), Vector3d(0, 0, 1), Vector3d(1, 2, -3).normalized()}) {
    const Matrix3d R = Eigen::AngleAxisd(M_PI, axis).toRotationMatrix();
    const Vector3d phi = so3::Log(R);
    EXPECT_NEAR(phi.norm(), M_PI, 1e-9);
    EXPECT_NEAR(std::abs(phi.normalized().dot(axis)), 1.0, 1e-9);
    EXPECT_LT((so3::Exp(phi) - R).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(So3, LogOfQuaternionAndItsNegativeAgree) {
  const Eigen::Quaterniond q = so3::ExpQ(Vector3d(0.4, -2.0, 1.0));
  const Eigen::Quaterniond neg(-q.w(), -q.x(), -q.y(), -q.z());
  EXPECT_LT((so3::LogQ(q) - so3::LogQ(neg)).norm(), 1e-14);
}

TEST(So3, RightJacobianMatchesCentralDifferences) {
  for (const Vector3d& phi : TestAngles()) {
    if (phi.norm() > 3.0) continue;  // Log's branch cut at pi makes differences meaningless
    const Matrix3d R = so3::Exp(phi);
    const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return so3::Log(R.transpose() * so3::Exp(phi + d));
    };
    const Eigen::MatrixXd num = NumericJacobian(f, 3);
    EXPECT_LT(RelMaxError(so3::RightJacobian(phi), num), 1e-6) << phi.transpose();
    const auto g = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return so3::Log(R * so3::Exp(d));
    };
    EXPECT_LT(RelMaxError(so3::RightJacobianInverse(phi), NumericJacobian(g, 3)), 1e-6)
        << phi.transpose();
  }
}

TEST(So3, RightJacobianInverseIsTheInverseIncludingNearPi) {
  for (const Vector3d& phi : TestAngles()) {
    const Matrix3d prod = so3::RightJacobian(phi) * so3::RightJacobianInverse(phi);
    EXPECT_TRUE(prod.allFinite());
    EXPECT_LT((prod - Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-10) << phi.transpose();
  }
  const Vector3d at_pi(0.0, 0.0, M_PI);
  EXPECT_TRUE(so3::RightJacobianInverse(at_pi).allFinite());
}

TEST(So3, QuaternionRightPlusJacobianMatchesCentralDifferences) {
  const Eigen::Quaterniond q = so3::ExpQ(Vector3d(0.3, 1.1, -0.5));
  const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
    return (q * so3::ExpQ(d)).coeffs();
  };
  EXPECT_LT(RelMaxError(so3::QuatRightPlusJacobian(q), NumericJacobian(f, 3)), 1e-8);
}

TEST(So3, WxyzHelpersKeepTheOrder) {
  const Eigen::Quaterniond q = so3::QuatFromWxyz(0.5, 0.5, -0.5, 0.5);
  EXPECT_DOUBLE_EQ(q.w(), 0.5);
  EXPECT_DOUBLE_EQ(q.y(), -0.5);
  EXPECT_EQ(so3::QuatToWxyz(q), Eigen::Vector4d(0.5, 0.5, -0.5, 0.5));
}

TEST(So3, OrthonormalizeProjectsOntoRotations) {
  Matrix3d m = so3::Exp(Vector3d(0.2, 0.3, -0.1));
  m(0, 1) += 1e-4;
  const Matrix3d R = so3::Orthonormalize(m);
  EXPECT_LT((R * R.transpose() - Matrix3d::Identity()).norm(), 1e-14);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
  EXPECT_LT((R - m).norm(), 1e-4);
}

TEST(Se3, ComposeInverseAndRetract) {
  const SE3 a(so3::ExpQ(Vector3d(0.1, 0.2, 0.3)), Vector3d(1, 2, 3));
  const SE3 b(so3::ExpQ(Vector3d(-0.4, 0.0, 0.9)), Vector3d(-2, 0.5, 1));
  const SE3 id = a * a.Inverse();
  EXPECT_LT(LogDecoupled(id).norm(), 1e-14);
  const Vector3d x(0.3, -0.2, 5.0);
  EXPECT_LT(((a * b) * x - a * (b * x)).norm(), 1e-13);
  EXPECT_LT((SE3::FromMatrix(a.Matrix()).Matrix() - a.Matrix()).norm(), 1e-14);
  Vector6d d;
  d << 0.1, 0.2, 0.3, 0.01, -0.02, 0.03;
  const SE3 r = RetractRight(a, d);
  EXPECT_LT((r.p - a.p - d.head<3>()).norm(), 1e-15);
  EXPECT_LT((so3::LogQ(a.q.conjugate() * r.q) - d.tail<3>()).norm(), 1e-14);
}

}  // namespace
}  // namespace fusemap
