// Per-axis IMU white-noise densities (ImuNoise::*_white_xyz): equal axes give bit for bit the
// scalar result, unequal axes the continuous-time variance of each axis at rest, and a
// propagated covariance that matches seeded noisy runs with those densities; and the
// densities a standstill gives (EstimateRestNoise) against the simulated ones.
#include <gtest/gtest.h>

#include <cmath>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/preintegration/imu_preintegration.h"
#include "fusemap/preintegration/imu_scenario.h"
#include "fusemap/preintegration/odometer_preintegration.h"
#include "fusemap/preintegration/rest_noise.h"

namespace fusemap {
namespace {

using Eigen::Vector3d;

ImuScenario Rotating() {
  return ImuScenario::ConstantRateAndAcceleration(
      so3::ExpQ(Vector3d(0.3, 0.0, 0.5)), Vector3d::Zero(), Vector3d(1, 2, 0),
      Vector3d(0.5, -0.8, 1.5), Vector3d(2.0, -1.0, 0.5));
}

ImuNoise Mems() {
  ImuNoise n;
  n.acc_white = 0.02;
  n.gyro_white = 0.002;
  n.acc_bias_rw = 0.01;
  n.gyro_bias_rw = 0.0005;
  return n;
}

TEST(PerAxisImuNoise, EqualAxesAreBitIdenticalToTheScalar) {
  const auto samples = SimulateImu(Rotating(), 0.0, 2.0, {});
  const ImuNoise scalar = Mems();
  ImuNoise axes = scalar;
  axes.acc_white_xyz = Vector3d::Constant(scalar.acc_white);
  axes.gyro_white_xyz = Vector3d::Constant(scalar.gyro_white);
  const auto a =
      ImuPreintegration::FromSamples(samples, scalar, Vector3d::Zero(), Vector3d::Zero());
  const auto b = ImuPreintegration::FromSamples(samples, axes, Vector3d::Zero(), Vector3d::Zero());
  EXPECT_TRUE((a.covariance().array() == b.covariance().array()).all());
  // The simulator's noise too: the same draws times the same densities.
  ImuSimOptions o;
  o.add_noise = true;
  o.seed = 7;
  o.noise = scalar;
  const auto na = SimulateImu(Rotating(), 0.0, 1.0, o);
  o.noise = axes;
  const auto nb = SimulateImu(Rotating(), 0.0, 1.0, o);
  ASSERT_EQ(na.size(), nb.size());
  for (size_t k = 0; k < na.size(); ++k) {
    EXPECT_TRUE(na[k].acc == nb[k].acc && na[k].gyro == nb[k].gyro) << k;
  }
  // The odometer pre-integration's gyro noise as well.
  std::vector<OdometerSample> odo;
  for (const ImuSample& s : samples) odo.push_back({s.t_ns, s.gyro, 1.0});
  OdometerNoise on;
  OdometerNoise on_axes = on;
  on_axes.gyro_white_xyz = Vector3d::Constant(on.gyro_white);
  const auto oa = OdometerPreintegration::FromSamples(odo, on, SE3(), Vector3d::Zero());
  const auto ob = OdometerPreintegration::FromSamples(odo, on_axes, SE3(), Vector3d::Zero());
  EXPECT_TRUE((oa.covariance().array() == ob.covariance().array()).all());
}

TEST(PerAxisImuNoise, EachAxisAtRestHasItsOwnContinuousTimeVariance) {
  ImuNoise n = Mems();
  n.gyro_white_xyz = Vector3d(0.02, 0.003, 0.002);
  n.acc_white_xyz = Vector3d(0.05, 0.005, 0.01);
  const double T = 1.0;
  const auto samples = SimulateImu(
      ImuScenario::AtRest(Eigen::Quaterniond::Identity(), Vector3d::Zero()), 0.0, T, {});
  const auto pre = ImuPreintegration::FromSamples(samples, n, Vector3d::Zero(), Vector3d::Zero());
  const Matrix15d P = pre.covariance();
  for (int i = 0; i < 3; ++i) {
    const double rot = n.gyro_white_xyz[i] * n.gyro_white_xyz[i] * T +
                       n.gyro_bias_rw * n.gyro_bias_rw * T * T * T / 3.0;
    EXPECT_NEAR(P(es::kTheta + i, es::kTheta + i) / rot, 1.0, 2e-3) << i;
    // Velocity: the accelerometer's sigma_a^2 T (plus the bias walk, plus gravity times the
    // tilt noise on the horizontal axes): at least the white part, and the smallest axis
    // stays far below the largest.
    EXPECT_GT(P(es::kV + i, es::kV + i), n.acc_white_xyz[i] * n.acc_white_xyz[i] * T * 0.99);
  }
  EXPECT_LT(P(es::kTheta + 2, es::kTheta + 2), 0.05 * P(es::kTheta, es::kTheta));
  // Vertical velocity (z, along gravity) has no tilt term: its white part is that of z alone.
  const double vz = n.acc_white_xyz.z() * n.acc_white_xyz.z() * T +
                    n.acc_bias_rw * n.acc_bias_rw * T * T * T / 3.0;
  EXPECT_NEAR(P(es::kV + 2, es::kV + 2) / vz, 1.0, 2e-3);
}

TEST(PerAxisImuNoise, CovarianceMatchesNoisyRunsWithThoseDensities) {
  ImuNoise n = Mems();
  n.gyro_white_xyz = Vector3d(0.004, 0.0005, 0.002);
  n.acc_white_xyz = Vector3d(0.04, 0.005, 0.02);
  ImuSimOptions clean;
  clean.rate_hz = 200.0;
  const ImuScenario sc = Rotating();
  const auto truth = ImuPreintegration::FromSamples(SimulateImu(sc, 0.0, 1.0, clean), n,
                                                    Vector3d::Zero(), Vector3d::Zero());
  Eigen::Matrix<double, 9, 9> S = Eigen::Matrix<double, 9, 9>::Zero();
  const int runs = 1500;
  for (int r = 0; r < runs; ++r) {
    ImuSimOptions noisy = clean;
    noisy.add_noise = true;
    noisy.noise = n;
    noisy.noise.acc_bias_rw = noisy.noise.gyro_bias_rw = 1e-12;  // white noise only
    noisy.seed = 5000u + static_cast<uint32_t>(r);
    const auto pre = ImuPreintegration::FromSamples(SimulateImu(sc, 0.0, 1.0, noisy), n,
                                                    Vector3d::Zero(), Vector3d::Zero());
    Eigen::Matrix<double, 9, 1> e;
    e << pre.alpha() - truth.alpha(), so3::LogQ(truth.delta_q().conjugate() * pre.delta_q()),
        pre.beta() - truth.beta();
    S += e * e.transpose() / runs;
  }
  ImuNoise white = n;
  white.acc_bias_rw = white.gyro_bias_rw = 1e-12;
  const Matrix15d P = ImuPreintegration::FromSamples(SimulateImu(sc, 0.0, 1.0, clean), white,
                                                     Vector3d::Zero(), Vector3d::Zero())
                          .covariance();
  // The same tolerance as the scalar Monte-Carlo test, per 3x3 block.
  for (int b = 0; b < 3; ++b) {
    const Eigen::Matrix3d Pb = P.block<3, 3>(3 * b, 3 * b);
    const double rel = (S.block<3, 3>(3 * b, 3 * b) - Pb).norm() / Pb.norm();
    EXPECT_LT(rel, 0.15) << "block " << b << "\n" << S.block<3, 3>(3 * b, 3 * b) << "\n" << Pb;
  }
  // ...and clearly closer than the scalar density of the noisiest axis would be.
  ImuNoise scalar = white;
  scalar.gyro_white_xyz.setZero();
  scalar.acc_white_xyz.setZero();
  scalar.gyro_white = 0.004;
  scalar.acc_white = 0.04;
  const Matrix15d Q = ImuPreintegration::FromSamples(SimulateImu(sc, 0.0, 1.0, clean), scalar,
                                                     Vector3d::Zero(), Vector3d::Zero())
                          .covariance();
  const Eigen::Matrix3d St = S.block<3, 3>(3, 3);
  EXPECT_LT((St - P.block<3, 3>(3, 3)).norm(), 0.3 * (St - Q.block<3, 3>(3, 3)).norm());
}

TEST(PerAxisImuNoise, InvalidTriplesAreRefused) {
  ImuNoise n;
  n.gyro_white_xyz = Vector3d(0.001, 0.0, 0.001);
  EXPECT_THROW(n.Validate(), ConfigError);
  n.gyro_white_xyz = Vector3d(0.001, std::nan(""), 0.001);
  EXPECT_THROW(n.Validate(), ConfigError);
  n.gyro_white_xyz.setZero();
  n.acc_white_xyz = Vector3d(-1.0, 1.0, 1.0);
  EXPECT_THROW(n.Validate(), ConfigError);
}

// A 20 s standstill between two drives: the estimate is within a few percent of the simulated
// per-axis densities (279 samples at 30 Hz on the Husky bag; 600 here).
TEST(RestNoise, StandstillGivesTheSimulatedDensities) {
  ImuSimOptions o;
  o.rate_hz = 30.0;
  o.add_noise = true;
  o.seed = 11;
  o.noise = Mems();
  o.noise.acc_bias_rw = o.noise.gyro_bias_rw = 1e-12;
  o.noise.gyro_white_xyz = Vector3d(0.004, 0.0005, 0.0004);
  o.noise.acc_white_xyz = Vector3d(0.005, 0.0008, 0.01);
  const auto imu = SimulateImu(
      ImuScenario::AtRest(Eigen::Quaterniond::Identity(), Vector3d::Zero()), 0.0, 40.0, o);
  std::vector<WheelSpeed> wheel;
  for (int k = 0; k <= 400; ++k) {
    const double t = 0.1 * k;
    wheel.push_back({SecToNs(t), t < 10.0 || t > 31.0 ? 1.0 : 0.0});
  }
  const RestNoise r = EstimateRestNoise(imu, wheel);
  ASSERT_TRUE(r.found);
  EXPECT_NEAR(NsToSec(r.t_start_ns), 10.5, 0.04);  // the stop at 10 s, trimmed
  EXPECT_NEAR(NsToSec(r.t_end_ns), 30.5, 0.04);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r.gyro_white[i] / o.noise.gyro_white_xyz[i], 1.0, 0.08) << i;
    EXPECT_NEAR(r.acc_white[i] / o.noise.acc_white_xyz[i], 1.0, 0.08) << i;
  }
  // Too short a standstill (4 s after the trim): none.
  for (WheelSpeed& w : wheel)
    w.speed = NsToSec(w.t_ns) < 10.0 || NsToSec(w.t_ns) > 15.0 ? 1.0 : 0.0;
  EXPECT_FALSE(EstimateRestNoise(imu, wheel).found);
}

}  // namespace
}  // namespace fusemap
