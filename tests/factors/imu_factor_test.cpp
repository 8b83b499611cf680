#include "fusemap/factors/imu_factor.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <cmath>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/preintegration/imu_scenario.h"
#include "test_support.h"

namespace fusemap {
namespace {

using Eigen::Vector3d;
using test::RelMaxError;

struct States {
  double pose_i[7], sb_i[9], pose_j[7], sb_j[9];
};

std::shared_ptr<ImuPreintegration> CirclePreintegration(const Vector3d& ba, const Vector3d& bg) {
  ImuSimOptions opt;
  opt.ba0 = ba;
  opt.bg0 = bg;
  const auto samples = SimulateImu(ImuScenario::Circle(12.0, 9.0), 0.0, 1.0, opt);
  ImuNoise noise;
  noise.acc_white = 0.02;
  noise.gyro_white = 0.002;
  noise.acc_bias_rw = 0.01;
  noise.gyro_bias_rw = 0.0005;
  return std::make_shared<ImuPreintegration>(
      ImuPreintegration::FromSamples(samples, noise, ba, bg));
}

States TruthPlusOffsets(double scale) {
  const ImuScenario sc = ImuScenario::Circle(12.0, 9.0);
  NavState xi = sc.StateAt(0.0), xj = sc.StateAt(1.0);
  // Offsets make every residual block non-zero (and the rotation residual far from small).
  xi.ba = Vector3d(0.02, -0.01, 0.03) * scale;
  xi.bg = Vector3d(0.002, 0.001, -0.003) * scale;
  xj.ba = xi.ba + Vector3d(0.01, 0.0, -0.02) * scale;
  xj.bg = xi.bg + Vector3d(-0.001, 0.002, 0.0) * scale;
  xj.p += Vector3d(0.3, -0.2, 0.1) * scale;
  xj.q = xj.q * so3::ExpQ(Vector3d(0.2, -0.1, 0.3) * scale);
  xj.v += Vector3d(-0.1, 0.2, 0.05) * scale;
  States s;
  PoseToArray(SE3(xi.q, xi.p), s.pose_i);
  SpeedBiasToArray(xi, s.sb_i);
  PoseToArray(SE3(xj.q, xj.p), s.pose_j);
  SpeedBiasToArray(xj, s.sb_j);
  return s;
}

// d r / d(tangent) of block b by central differences through the retraction.
Eigen::MatrixXd NumericBlock(const ImuFactor& f, const States& s, int b) {
  const int tangent = (b % 2 == 0) ? 6 : 9;
  const int ambient = (b % 2 == 0) ? 7 : 9;
  const PoseManifold pm;
  auto eval = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
    States t = s;
    double* blocks[4] = {t.pose_i, t.sb_i, t.pose_j, t.sb_j};
    const double* orig[4] = {s.pose_i, s.sb_i, s.pose_j, s.sb_j};
    if (tangent == 6) {
      pm.Plus(orig[b], d.data(), blocks[b]);
    } else {
      for (int k = 0; k < ambient; ++k) blocks[b][k] = orig[b][k] + d[k];
    }
    Vector15d r;
    const double* params[4] = {t.pose_i, t.sb_i, t.pose_j, t.sb_j};
    f.Evaluate(params, r.data(), nullptr);
    return r;
  };
  return test::NumericJacobian(eval, tangent, 1e-6);
}

Eigen::MatrixXd AnalyticTangentBlock(const ImuFactor& f, const States& s, int b) {
  double J0[15 * 7], J1[15 * 9], J2[15 * 7], J3[15 * 9];
  double* jac[4] = {J0, J1, J2, J3};
  const double* params[4] = {s.pose_i, s.sb_i, s.pose_j, s.sb_j};
  Vector15d r;
  f.Evaluate(params, r.data(), jac);
  if (b % 2 == 1) return Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>>(jac[b]);
  double P[42];
  PoseManifold().PlusJacobian(b == 0 ? s.pose_i : s.pose_j, P);
  return Eigen::Map<Eigen::Matrix<double, 15, 7, Eigen::RowMajor>>(jac[b]) *
         Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>>(P);
}

TEST(ImuFactor, AnalyticJacobiansMatchCentralDifferencesThroughTheRetraction) {
  const Vector3d lin_ba(0.01, 0.0, -0.01), lin_bg(0.001, -0.001, 0.0);
  for (double scale : {0.0, 1.0, 4.0}) {
    const ImuFactor f(CirclePreintegration(lin_ba, lin_bg));
    const States s = TruthPlusOffsets(scale);
    for (int b = 0; b < 4; ++b) {
      const Eigen::MatrixXd num = NumericBlock(f, s, b);
      const Eigen::MatrixXd ana = AnalyticTangentBlock(f, s, b);
      EXPECT_LT(RelMaxError(ana, num), 1e-6) << "block " << b << " scale " << scale;
    }
  }
}

TEST(ImuFactor, ResidualIsZeroAtTheTruthAndWeightedBySqrtInformation) {
  const auto pre = CirclePreintegration(Vector3d::Zero(), Vector3d::Zero());
  const ImuFactor f(pre);
  const States s = TruthPlusOffsets(0.0);
  const double* params[4] = {s.pose_i, s.sb_i, s.pose_j, s.sb_j};
  Vector15d r;
  f.Evaluate(params, r.data(), nullptr);
  // 1e-4 m of integration error against a sqrt-information of ~1e3 / m.
  EXPECT_LT(r.norm(), 0.5);
  const Matrix15d L = f.sqrt_information();
  EXPECT_LT((L.transpose() * L * pre->covariance() - Matrix15d::Identity()).cwiseAbs().maxCoeff(),
            1e-6);
}

TEST(ImuFactor, TwoKeyFrameProblemReturnsToTheTruth) {
  const Vector3d ba(0.05, -0.03, 0.02), bg(0.004, -0.002, 0.003);
  ImuSimOptions opt;
  opt.ba0 = ba;
  opt.bg0 = bg;
  const ImuScenario sc = ImuScenario::ConstantRateAndAcceleration(
      so3::ExpQ(Vector3d(0.1, -0.2, 0.7)), Vector3d(5, 1, 0), Vector3d(4, 1, 0),
      Vector3d(0.1, 0.05, 0.6), Vector3d(0.8, -0.4, 0.1));
  const auto samples = SimulateImu(sc, 0.0, 1.0, opt);
  // Linearised at zero bias: the solve must also move through the first-order correction.
  auto pre = std::make_shared<ImuPreintegration>(
      ImuPreintegration::FromSamples(samples, ImuNoise{}, Vector3d::Zero(), Vector3d::Zero()));

  NavState xi = sc.StateAt(0.0);
  xi.ba = ba;
  xi.bg = bg;
  NavState xj = sc.StateAt(1.0);
  xj.ba = ba;
  xj.bg = bg;
  States s;
  PoseToArray(SE3(xi.q, xi.p), s.pose_i);
  SpeedBiasToArray(xi, s.sb_i);
  // Start j off the truth: 0.5 m, 3 deg, 0.3 m/s.
  PoseToArray(SE3(xj.q * so3::ExpQ(Vector3d(0.03, -0.04, 0.02)), xj.p + Vector3d(0.3, -0.4, 0.1)),
              s.pose_j);
  NavState xj0 = xj;
  xj0.v += Vector3d(0.2, 0.2, -0.1);
  xj0.ba.setZero();
  xj0.bg.setZero();
  SpeedBiasToArray(xj0, s.sb_j);

  ceres::Problem problem;
  auto* factor = new ImuFactor(pre);
  problem.AddResidualBlock(factor, nullptr, s.pose_i, s.sb_i, s.pose_j, s.sb_j);
  problem.SetManifold(s.pose_i, new PoseManifold);
  problem.SetManifold(s.pose_j, new PoseManifold);
  problem.SetParameterBlockConstant(s.pose_i);
  problem.SetParameterBlockConstant(s.sb_i);
  ceres::Solver::Options options;
  options.max_num_iterations = 50;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  for (int round = 0; round < 2; ++round) {
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    ASSERT_TRUE(summary.IsSolutionUsable()) << summary.FullReport();
    factor->RelinearizeIfNeeded(s.sb_i);
  }
  const SE3 Tj = PoseFromArray(s.pose_j);
  EXPECT_LT((Tj.p - xj.p).norm(), 1e-4);
  EXPECT_LT(so3::LogQ(Tj.q.conjugate() * xj.q).norm(), 1e-5);
  EXPECT_LT((Eigen::Map<const Vector3d>(s.sb_j) - xj.v).norm(), 1e-4);
  EXPECT_LT((Eigen::Map<const Vector3d>(s.sb_j + 3) - ba).norm(), 1e-9);
  EXPECT_LT((Eigen::Map<const Vector3d>(s.sb_j + 6) - bg).norm(), 1e-9);
  // The bias moved past the threshold, so the factor re-integrated at the solved bias.
  EXPECT_LT((pre->lin_bg() - bg).norm(), 1e-12);
}

TEST(ImuFactor, RejectsACovarianceThatIsNotPositiveDefinite) {
  Matrix15d bad = Matrix15d::Identity();
  bad(4, 4) = -1.0;
  EXPECT_THROW(SqrtInformation(bad, "test"), NumericError);
  bad(4, 4) = std::nan("");
  EXPECT_THROW(SqrtInformation(bad, "test"), NumericError);
}

}  // namespace
}  // namespace fusemap
