// The GNSS error state (gnss_bias_factor.h): analytic Jacobians against central differences, a
// Monte-Carlo check that the key-frame graph with the error state claims the spread its
// position estimate really has under Gauss-Markov fix errors (the split estimated from the fix
// residuals: gnss_noise_estimate_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "fusemap/backend/gnss_noise_estimate.h"
#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/factors/gnss_bias_factor.h"
#include "fusemap/factors/gnss_factor.h"
#include "jacobian_check.h"

namespace fusemap {
namespace {

Eigen::Matrix3d SomeCovariance() {
  Eigen::Matrix3d a;
  a << 1.2, 0.1, 0.0, 0.1, 0.8, 0.05, 0.0, 0.05, 2.0;
  return a;
}

TEST(GnssErrorState, JacobiansMatchCentralDifferences) {
  double pose[7];
  PoseToArray(SE3(so3::ExpQ(Eigen::Vector3d(0.2, -0.4, 1.1)), Eigen::Vector3d(3.0, -2.0, 0.5)),
              pose);
  double bi[3] = {0.3, -0.7, 0.2}, bj[3] = {-0.1, 0.4, 0.9};
  const GnssPositionFactor fix(Eigen::Vector3d(2.5, -1.0, 0.0), SomeCovariance(),
                               Eigen::Vector3d(0.4, -0.2, 0.9),
                               GnssPositionFactor::ErrorState::kInState);
  ASSERT_EQ(fix.parameter_block_sizes(), (std::vector<int32_t>{7, 3}));
  EXPECT_LT(test::MaxJacobianError(fix, {{pose, true}, {bj, false}}), 1e-6);
  // Without the error block: the same residual less the error.
  const GnssPositionFactor plain(Eigen::Vector3d(2.5, -1.0, 0.0), SomeCovariance(),
                                 Eigen::Vector3d(0.4, -0.2, 0.9));
  ASSERT_EQ(plain.parameter_block_sizes(), (std::vector<int32_t>{7}));
  EXPECT_LT(test::MaxJacobianError(plain, {{pose, true}}), 1e-6);
  double zero[3] = {0.0, 0.0, 0.0};
  const double* with_zero[2] = {pose, zero};
  const double* pose_only[1] = {pose};
  Eigen::Vector3d r_fix, r_plain;
  fix.Evaluate(with_zero, r_fix.data(), nullptr);
  plain.Evaluate(pose_only, r_plain.data(), nullptr);
  EXPECT_LT((r_fix - r_plain).norm(), 1e-15);
  const GnssBiasLinkFactor link(0.4, 14.4, SomeCovariance());
  EXPECT_NEAR(link.rho(), std::exp(-0.4 / 14.4), 1e-15);
  EXPECT_LT(test::MaxJacobianError(link, {{bi, false}, {bj, false}}), 1e-6);
  const GnssBiasPriorFactor prior(SomeCovariance());
  EXPECT_LT(test::MaxJacobianError(prior, {{bi, false}}), 1e-6);
  EXPECT_THROW(GnssBiasLinkFactor(0.0, 14.4, SomeCovariance()), NumericError);
  EXPECT_THROW(GnssBiasLinkFactor(1.0, 0.0, SomeCovariance()), NumericError);
  // Another correlation time: the same as a link made with it.
  GnssBiasLinkFactor moved(0.4, 14.4, SomeCovariance());
  moved.SetCorrelationTime(30.0);
  const GnssBiasLinkFactor made(0.4, 30.0, SomeCovariance());
  const double* both[2] = {bi, bj};
  Eigen::Vector3d r_moved, r_made;
  moved.Evaluate(both, r_moved.data(), nullptr);
  made.Evaluate(both, r_made.data(), nullptr);
  EXPECT_NEAR(moved.rho(), made.rho(), 1e-15);
  EXPECT_LT((r_moved - r_made).norm(), 1e-12 * r_made.norm());
}

// One antenna standing still for 60 s, fixes at 1 Hz with a Gauss-Markov error (sigma 1.5 m,
// tau 20 s) plus 0.5 m white noise, key frames tied by near-exact odometry. The graph's marginal
// covariance of the position must match the spread of the estimate over 400 runs (the sampling
// error of a variance from 400 runs is 7 %: tolerance 20 %), where independent fixes of the same
// total variance claim about a sixth of it.
TEST(GnssErrorState, MonteCarloSpreadMatchesTheClaimedCovariance) {
  const double sb = 1.5, sw = 0.5, tau = 20.0, dt = 1.0;
  const int n = 60, runs = 400;
  const double rho = std::exp(-dt / tau);
  const Eigen::Matrix3d cov_b = sb * sb * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d cov_w = sw * sw * Eigen::Matrix3d::Identity();
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  auto randn3 = [&] { return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)); };
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  double claimed_xx = 0.0;
  for (int r = 0; r < runs; ++r) {
    KeyFrameGraphConfig gc;
    gc.use.lidar = gc.use.imu = gc.use.loop = gc.use.wheel = false;
    gc.use.prior = gc.use.gnss = gc.use.odometry = true;
    KeyFrameGraph g(gc);
    RelativePoseMeasurement still;
    still.covariance = 1e-8 * Matrix6d::Identity();
    Eigen::Vector3d e = sb * randn3();
    for (int k = 0; k < n; ++k) {
      NavState s;
      s.t_ns = SecToNs(dt * k);
      g.AddKeyFrame(s);
      if (k > 0) {
        e = rho * e + sb * std::sqrt(1.0 - rho * rho) * randn3();
        g.AddOdometry(k - 1, k, still);
        g.AddGnssErrorLink(k - 1, k, dt, tau, cov_b);
      } else {
        // The heading, which position fixes without a lever arm leave free: held by the prior.
        Matrix6d prior_cov = Matrix6d::Identity() * 1e-8;
        prior_cov.topLeftCorner<3, 3>() *= 1e14;
        g.AddPrior(0, s, prior_cov, Matrix9d::Identity());
        g.AddGnssErrorPrior(0, cov_b);
      }
      g.AddGnssWithError(k, e + sw * randn3(), cov_w);
    }
    g.Optimize(SolveKind::kBatch);
    const Eigen::Vector3d p = g.State(n - 1).p;
    spread += p * p.transpose();
    if (r == 0) claimed_xx = g.PoseCovariances({n - 1})[0](0, 0);
  }
  spread /= runs;
  const double measured_xx = spread.trace() / 3.0;
  const double white_claim = (sb * sb + sw * sw) / n;
  std::printf("position variance: measured %.4f, claimed %.4f, independent fixes claim %.4f m^2\n",
              measured_xx, claimed_xx, white_claim);
  EXPECT_NEAR(measured_xx / claimed_xx, 1.0, 0.2);
  EXPECT_GT(measured_xx / white_claim, 4.0);
}

}  // namespace
}  // namespace fusemap
