// Every analytic Jacobian of the back end's factors against central differences through the
// retraction, at random poses and large residuals.
#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>

#include <random>

#include "fusemap/core/so3.h"
#include "fusemap/factors/g2o_se3_factor.h"
#include "fusemap/factors/gnss_factor.h"
#include "fusemap/factors/lidar_jitter_factor.h"
#include "fusemap/factors/prior_factor.h"
#include "fusemap/factors/relative_pose_factor.h"
#include "fusemap/factors/sqrt_information.h"
#include "jacobian_check.h"

namespace fusemap {
namespace {

using test::BlockSpec;

SE3 RandomPose(std::mt19937& rng, double trans = 5.0, double rot = 3.0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d p(trans * u(rng), trans * u(rng), trans * u(rng));
  Eigen::Vector3d phi(u(rng), u(rng), u(rng));
  phi = phi.normalized() * (rot * std::abs(u(rng)));
  return {so3::ExpQ(phi), p};
}

template <int N>
Eigen::Matrix<double, N, N> RandomSpd(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Matrix<double, N, N> A;
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) A(r, c) = u(rng);
  return A * A.transpose() + 0.5 * Eigen::Matrix<double, N, N>::Identity();
}

constexpr double kTol = 1e-6;

TEST(RelativePoseFactor, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const SE3 Ti = RandomPose(rng), Tj = RandomPose(rng), Z = RandomPose(rng, 2.0, 2.5);
    const RelativePoseFactor f(RelativePoseMeasurement{Z, RandomSpd<6>(rng)});
    double xi[7], xj[7];
    PoseToArray(Ti, xi);
    PoseToArray(Tj, xj);
    EXPECT_LT(test::MaxJacobianError(f, {{xi, true}, {xj, true}}), kTol) << "trial " << trial;
  }
}

TEST(RelativePoseFactor, ZeroAtTheMeasurementAndLidarCarry) {
  std::mt19937 rng(2);
  const SE3 Ti = RandomPose(rng), Tj = RandomPose(rng), T_b_l = RandomPose(rng, 1.0, 0.5);
  // The lidar sees T_li_lj = T_l_b T_bi_bj T_b_l; carried back it must give zero residual.
  const SE3 T_bi_bj = Ti.Inverse() * Tj;
  const SE3 T_li_lj = T_b_l.Inverse() * T_bi_bj * T_b_l;
  const RelativePoseFactor f(
      RelativePoseMeasurement::FromLidar(T_li_lj, Matrix6d::Identity(), T_b_l));
  EXPECT_LT(f.Error(Ti, Tj).norm(), 1e-12);
}

TEST(RelativePoseFactor, LidarCovarianceCarriedByTheAdjoint) {
  // A small lidar-frame error e_l maps to the body-frame error AdjointDecoupled(T_b_l) e_l.
  std::mt19937 rng(3);
  const SE3 T_b_l = RandomPose(rng, 1.0, 0.5), X_l = RandomPose(rng, 2.0, 0.5);
  Vector6d e_l;
  e_l << 1e-6, -2e-6, 3e-6, 2e-6, 1e-6, -1e-6;
  const SE3 X_l_err = X_l * SE3(so3::ExpQ(e_l.tail<3>()), e_l.head<3>());
  const SE3 X_b = T_b_l * X_l * T_b_l.Inverse(), X_b_err = T_b_l * X_l_err * T_b_l.Inverse();
  const Vector6d e_b = LogDecoupled(X_b.Inverse() * X_b_err);
  EXPECT_LT((e_b - AdjointDecoupled(T_b_l) * e_l).norm(), 1e-10);
}

Vector6d RandomJitter(std::mt19937& rng, double trans, double rot) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vector6d e;
  e << trans * u(rng), trans * u(rng), trans * u(rng), rot * u(rng), rot * u(rng), rot * u(rng);
  return e;
}

TEST(LidarJitterStepFactor, JacobiansMatchCentralDifferences) {
  // Jitters far larger than a front end's (up to 0.5 m and 0.8 rad) so that every term of the
  // chain through B = T (+) e is exercised.
  std::mt19937 rng(21);
  for (int trial = 0; trial < 20; ++trial) {
    const SE3 Ti = RandomPose(rng), Tj = RandomPose(rng), Z = RandomPose(rng, 2.0, 2.5);
    const LidarJitterStepFactor f(RelativePoseMeasurement{Z, RandomSpd<6>(rng)});
    double xi[7], xj[7];
    PoseToArray(Ti, xi);
    PoseToArray(Tj, xj);
    Vector6d ei = RandomJitter(rng, 0.5, 0.8), ej = RandomJitter(rng, 0.5, 0.8);
    EXPECT_LT(
        test::MaxJacobianError(f, {{xi, true}, {ei.data(), false}, {xj, true}, {ej.data(), false}}),
        kTol)
        << "trial " << trial;
  }
}

TEST(LidarJitterStepFactor, ZeroJitterIsTheRelativePoseFactorAndJitterMovesTheEnds) {
  std::mt19937 rng(22);
  const SE3 Ti = RandomPose(rng), Tj = RandomPose(rng), Z = RandomPose(rng, 2.0, 1.0);
  const Matrix6d cov = RandomSpd<6>(rng);
  const RelativePoseFactor plain(RelativePoseMeasurement{Z, cov});
  const LidarJitterStepFactor jittered(RelativePoseMeasurement{Z, cov});
  double xi[7], xj[7];
  PoseToArray(Ti, xi);
  PoseToArray(Tj, xj);
  Vector6d zero = Vector6d::Zero();
  const Eigen::VectorXd r_plain = test::EvaluateResidual(plain, {xi, xj});
  EXPECT_LT((test::EvaluateResidual(jittered, {xi, zero.data(), xj, zero.data()}) - r_plain).norm(),
            1e-12);
  // A jitter e at both ends is the plain factor between T_i (+) e and T_j (+) e.
  const Vector6d e = RandomJitter(rng, 0.3, 0.4);
  const JitteredPose bi(Ti, e), bj(Tj, e);
  double bxi[7], bxj[7];
  PoseToArray(bi.B, bxi);
  PoseToArray(bj.B, bxj);
  Vector6d ee = e;
  EXPECT_LT((test::EvaluateResidual(jittered, {xi, ee.data(), xj, ee.data()}) -
             test::EvaluateResidual(plain, {bxi, bxj}))
                .norm(),
            1e-12);
}

TEST(LidarJitterPriorFactor, JacobianMatchesCentralDifferences) {
  std::mt19937 rng(23);
  const LidarJitterPriorFactor f(RandomSpd<6>(rng));
  Vector6d e = RandomJitter(rng, 0.1, 0.1);
  EXPECT_LT(test::MaxJacobianError(f, {{e.data(), false}}), kTol);
  Matrix6d bad = Matrix6d::Identity();
  bad(2, 2) = -1.0;
  EXPECT_THROW(LidarJitterPriorFactor{bad}, NumericError);
}

TEST(G2oSe3Factor, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    // Include residual rotations past 90 deg so that the w >= 0 sign flip is exercised.
    const SE3 Ti = RandomPose(rng), Tj = RandomPose(rng), Z = RandomPose(rng, 2.0, 3.0);
    const G2oSe3Factor f(Z, SqrtInformationFromInformation<6>(RandomSpd<6>(rng), "test"));
    double xi[7], xj[7];
    PoseToArray(Ti, xi);
    PoseToArray(Tj, xj);
    EXPECT_LT(test::MaxJacobianError(f, {{xi, true}, {xj, true}}), kTol) << "trial " << trial;
  }
}

TEST(G2oSe3Factor, ErrorIsTranslationAndCanonicalQuaternionVector) {
  // D = Z^-1 Ti^-1 Tj with a rotation of 200 deg: q_D has w < 0 before the sign fix.
  const SE3 Ti = SE3::Identity();
  const SE3 Tj(
      Eigen::Quaterniond(Eigen::AngleAxisd(200.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d(1, 2, 3));
  const G2oSe3Factor f(SE3::Identity(), Matrix6d::Identity());
  const Vector6d e = f.Error(Ti, Tj);
  EXPECT_NEAR(e[0], 1.0, 1e-12);
  EXPECT_NEAR(e[2], 3.0, 1e-12);
  // q_D = (w cos 100 deg, z sin 100 deg) has w < 0; the canonical one is its negative.
  EXPECT_NEAR(e[5], -std::sin(100.0 * M_PI / 180.0), 1e-12);
  double r[6], xi[7], xj[7];
  PoseToArray(Ti, xi);
  PoseToArray(Tj, xj);
  const double* params[2] = {xi, xj};
  ASSERT_TRUE(f.Evaluate(params, r, nullptr));
  EXPECT_NEAR(r[5], e[5], 1e-12);
}

TEST(GnssPositionFactor, JacobianMatchesCentralDifferences) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    const SE3 T = RandomPose(rng);
    const GnssPositionFactor f(Eigen::Vector3d(1, 2, 3), RandomSpd<3>(rng),
                               Eigen::Vector3d(0.3, -0.2, 1.5));
    double x[7];
    PoseToArray(T, x);
    EXPECT_LT(test::MaxJacobianError(f, {{x, true}}), kTol);
  }
}

TEST(GnssPositionFactor, ResidualUsesTheLeverArm) {
  const SE3 T(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ())),
              Eigen::Vector3d(10, 0, 0));
  const Eigen::Vector3d p_b_a(1, 0, 0);
  const GnssPositionFactor f(Eigen::Vector3d(10, 1, 0), Eigen::Matrix3d::Identity(), p_b_a);
  double x[7], r[3];
  PoseToArray(T, x);
  const double* params[1] = {x};
  ASSERT_TRUE(f.Evaluate(params, r, nullptr));
  EXPECT_LT(Eigen::Vector3d(r[0], r[1], r[2]).norm(), 1e-12);
}

TEST(PriorFactors, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(6);
  for (int trial = 0; trial < 10; ++trial) {
    const PosePriorFactor f(RandomPose(rng), RandomSpd<6>(rng));
    double x[7];
    PoseToArray(RandomPose(rng), x);
    EXPECT_LT(test::MaxJacobianError(f, {{x, true}}), kTol);
    Vector9d sb0 = Vector9d::Random();
    const SpeedBiasPriorFactor g(sb0, RandomSpd<9>(rng));
    Vector9d sb = Vector9d::Random();
    EXPECT_LT(test::MaxJacobianError(g, {{sb.data(), false}}), kTol);
  }
}

TEST(SqrtInformation, RejectsMatricesThatAreNotPositiveDefinite) {
  Matrix6d bad = Matrix6d::Identity();
  bad(3, 3) = -1.0;
  EXPECT_THROW(SqrtInformationFromInformation<6>(bad, "edge"), NumericError);
  EXPECT_THROW(RelativePoseFactor(RelativePoseMeasurement{SE3::Identity(), bad}), NumericError);
  EXPECT_THROW(
      GnssPositionFactor(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero(), Eigen::Vector3d::Zero()),
      NumericError);
}

}  // namespace
}  // namespace fusemap
