// The bias Jacobians of the pre-integration are the derivatives of the mid-point integration:
// compared with central differences of re-integration, taken through the rotation retraction.
#include <gtest/gtest.h>

#include "fusemap/core/so3.h"
#include "fusemap/preintegration/imu_preintegration.h"
#include "fusemap/preintegration/imu_scenario.h"
#include "test_support.h"

namespace fusemap {
namespace {

using Eigen::Vector3d;
using test::NumericJacobian;
using test::RelMaxError;

class BiasJacobians : public ::testing::Test {
 protected:
  void SetUp() override {
    const ImuScenario sc = ImuScenario::ConstantRateAndAcceleration(
        so3::ExpQ(Vector3d(0.2, 0.1, -0.4)), Vector3d::Zero(), Vector3d(3, 0, 0),
        Vector3d(0.4, -0.6, 1.2), Vector3d(1.0, -0.5, 0.3));
    samples_ = SimulateImu(sc, 0.0, 0.8, {});
  }
  ImuPreintegration At(const Vector3d& ba, const Vector3d& bg) const {
    return ImuPreintegration::FromSamples(samples_, ImuNoise{}, ba, bg);
  }
  std::vector<ImuSample> samples_;
  const Vector3d ba_{0.05, -0.02, 0.1};
  const Vector3d bg_{0.003, 0.01, -0.004};
};

TEST_F(BiasJacobians, MatchCentralDifferences) {
  const ImuPreintegration ref = At(ba_, bg_);
  // Perturbation d = [dba, dbg] (6).
  const auto delta = [&](const Eigen::VectorXd& d, int which) -> Eigen::VectorXd {
    const ImuPreintegration p = At(ba_ + d.head<3>(), bg_ + d.tail<3>());
    if (which == 0) return p.alpha();
    if (which == 1) return so3::LogQ(ref.delta_q().conjugate() * p.delta_q());
    return p.beta();
  };
  Eigen::Matrix<double, 9, 6> analytic = Eigen::Matrix<double, 9, 6>::Zero();
  analytic.block<3, 3>(0, 0) = ref.d_alpha_d_ba();
  analytic.block<3, 3>(0, 3) = ref.d_alpha_d_bg();
  analytic.block<3, 3>(3, 3) = ref.d_theta_d_bg();
  analytic.block<3, 3>(6, 0) = ref.d_beta_d_ba();
  analytic.block<3, 3>(6, 3) = ref.d_beta_d_bg();
  for (int which = 0; which < 3; ++which) {
    const Eigen::MatrixXd num =
        NumericJacobian([&](const Eigen::VectorXd& d) { return delta(d, which); }, 6, 1e-5);
    const Eigen::MatrixXd ana = analytic.block<3, 6>(3 * which, 0);
    EXPECT_LT(RelMaxError(ana, num), 1e-6) << "block row " << which << "\nanalytic\n"
                                           << ana << "\nnumeric\n"
                                           << num;
  }
  // The full J also carries the identity on the bias rows.
  const Matrix15d J = ref.Jacobian();
  const Eigen::Matrix<double, 6, 6> bias_rows = J.block<6, 6>(9, 9);
  EXPECT_TRUE(bias_rows.isIdentity(0.0));
  const Eigen::Matrix3d theta_ba = J.block<3, 3>(3, 9);
  EXPECT_TRUE(theta_ba.isZero(0.0));
}

TEST_F(BiasJacobians, FirstOrderCorrectionTracksReintegrationForSmallBiasChanges) {
  const ImuPreintegration ref = At(ba_, bg_);
  const Vector3d dba(0.01, -0.005, 0.008), dbg(0.001, -0.0015, 0.0008);
  const ImuPreintegration exact = At(ba_ + dba, bg_ + dbg);
  // Second-order remainder: |d|^2 scale.
  EXPECT_LT((ref.CorrectedAlpha(ba_ + dba, bg_ + dbg) - exact.alpha()).norm(), 2e-6);
  EXPECT_LT((ref.CorrectedBeta(ba_ + dba, bg_ + dbg) - exact.beta()).norm(), 5e-6);
  EXPECT_LT(so3::LogQ(ref.CorrectedDeltaQ(bg_ + dbg).conjugate() * exact.delta_q()).norm(), 1e-6);
}

TEST_F(BiasJacobians, ReintegratesOnlyPastTheThreshold) {
  ReintegrationThreshold th;
  th.acc = 0.05;
  th.gyro = 0.005;
  ImuPreintegration p = ImuPreintegration::FromSamples(samples_, ImuNoise{}, ba_, bg_, th);
  EXPECT_FALSE(p.ReintegrateIfNeeded(ba_ + Vector3d(0.04, 0, 0), bg_));
  EXPECT_EQ(p.lin_ba(), ba_);
  const Vector3d new_bg = bg_ + Vector3d(0, 0.006, 0);
  EXPECT_TRUE(p.ReintegrateIfNeeded(ba_, new_bg));
  EXPECT_EQ(p.lin_bg(), new_bg);
  const ImuPreintegration fresh = At(ba_, new_bg);
  EXPECT_LT((p.alpha() - fresh.alpha()).norm(), 1e-15);
  EXPECT_LT((p.covariance() - fresh.covariance()).norm(), 1e-18);
}

}  // namespace
}  // namespace fusemap
