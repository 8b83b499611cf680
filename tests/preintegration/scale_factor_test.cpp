// The scale-factor term of the pre-integration covariances (docs/math.md, "Scale-factor
// uncertainty"): the scale Jacobians against central differences of re-integration, the
// covariance against the sample covariance of deltas integrated with drawn scale errors, and
// the covariance without a scale sigma unchanged.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <random>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/preintegration/imu_preintegration.h"
#include "fusemap/preintegration/imu_scenario.h"
#include "fusemap/preintegration/odometer_preintegration.h"
#include "test_support.h"
#include "vehicle_sim.h"

namespace fusemap {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using test::NumericJacobian;
using test::RelMaxError;

// A turning, accelerating motion: every axis of both sensors carries signal.
ImuScenario Turning() {
  return ImuScenario::ConstantRateAndAcceleration(
      so3::ExpQ(Vector3d(0.2, 0.1, -0.4)), Vector3d::Zero(), Vector3d(3, 0, 0),
      Vector3d(0.4, -0.6, 1.2), Vector3d(1.0, -0.5, 0.3));
}

// The readings with per-axis scale errors removed to first order, as the Jacobian models them.
std::vector<ImuSample> Rescaled(std::vector<ImuSample> s, const Vector3d& ba, const Vector3d& bg,
                                const Vector3d& sa, const Vector3d& sg) {
  for (ImuSample& x : s) {
    x.acc -= sa.cwiseProduct(x.acc - ba);
    x.gyro -= sg.cwiseProduct(x.gyro - bg);
  }
  return s;
}

ImuNoise WithScale(double acc, double gyro) {
  ImuNoise n;
  n.acc_scale_sigma = acc;
  n.gyro_scale_sigma = gyro;
  return n;
}

TEST(ImuScaleFactor, JacobianMatchesCentralDifferences) {
  const auto samples = SimulateImu(Turning(), 0.0, 0.8, {});
  const Vector3d ba(0.05, -0.02, 0.1), bg(0.003, 0.01, -0.004);
  const ImuNoise noise = WithScale(1e-3, 1e-3);
  const auto pre = ImuPreintegration::FromSamples(samples, noise, ba, bg);
  const auto f = [&](const Eigen::VectorXd& d) {
    const auto p = ImuPreintegration::FromSamples(
        Rescaled(samples, ba, bg, d.head<3>(), d.tail<3>()), noise, ba, bg);
    Eigen::VectorXd out(9);
    out << p.alpha() - pre.alpha(), so3::LogQ(pre.delta_q().conjugate() * p.delta_q()),
        p.beta() - pre.beta();
    return out;
  };
  const Eigen::MatrixXd numeric = NumericJacobian(f, 6, 1e-6);
  const Eigen::MatrixXd analytic = pre.ScaleJacobian();
  // The step is the bias Jacobians' exact discrete derivative with the reading as the bias.
  std::cout << "IMU scale Jacobian: max relative error " << RelMaxError(analytic, numeric) << "\n";
  EXPECT_LT(RelMaxError(analytic, numeric), 1e-6) << "analytic\n"
                                                  << analytic << "\nnumeric\n"
                                                  << numeric;
  // Not tracked without a scale sigma.
  EXPECT_TRUE(ImuPreintegration::FromSamples(samples, ImuNoise{}, ba, bg).ScaleJacobian().isZero());
}

// Scale errors drawn per run (sigma 5e-3, so that they dominate the white noise) on top of the
// configured white noise and bias walk: the sample covariance of the deltas against the
// covariance with the scale term, per block, traces within 10 % (2000 runs: the trace of a
// block is estimated to about 3 %); without the term the propagation misses most of it.
TEST(ImuScaleFactor, CovarianceMatchesMonteCarloWithDrawnScaleErrors) {
  const double T = 1.0, sigma = 5e-3;
  const ImuNoise noise = WithScale(sigma, sigma);
  const auto clean = SimulateImu(Turning(), 0.0, T, {});
  const auto truth =
      ImuPreintegration::FromSamples(clean, noise, Vector3d::Zero(), Vector3d::Zero());
  const Matrix15d P = truth.covariance();
  const Matrix15d P0 =
      ImuPreintegration::FromSamples(clean, WithScale(0, 0), Vector3d::Zero(), Vector3d::Zero())
          .covariance();
  std::mt19937_64 rng(77);
  std::normal_distribution<double> n01;
  const int runs = 2000;
  Eigen::Matrix<double, 9, 9> S = Eigen::Matrix<double, 9, 9>::Zero();
  for (int r = 0; r < runs; ++r) {
    ImuSimOptions o;
    o.add_noise = true;
    o.noise = noise;
    o.seed = 5000u + static_cast<uint32_t>(r);
    auto meas = SimulateImu(Turning(), 0.0, T, o);
    const Vector3d sa = sigma * Vector3d(n01(rng), n01(rng), n01(rng));
    const Vector3d sg = sigma * Vector3d(n01(rng), n01(rng), n01(rng));
    for (size_t k = 0; k < meas.size(); ++k) {  // (1 + s) times the true reading
      meas[k].acc += sa.cwiseProduct(clean[k].acc);
      meas[k].gyro += sg.cwiseProduct(clean[k].gyro);
    }
    const auto pre =
        ImuPreintegration::FromSamples(meas, noise, Vector3d::Zero(), Vector3d::Zero());
    Eigen::Matrix<double, 9, 1> e;
    e << pre.alpha() - truth.alpha(), so3::LogQ(truth.delta_q().conjugate() * pre.delta_q()),
        pre.beta() - truth.beta();
    S += e * e.transpose();
  }
  S /= runs;
  const char* names[] = {"alpha", "theta", "beta"};
  for (int b = 0; b < 3; ++b) {
    const double sample = S.block<3, 3>(3 * b, 3 * b).trace();
    const double with = P.block<3, 3>(3 * b, 3 * b).trace();
    const double without = P0.block<3, 3>(3 * b, 3 * b).trace();
    std::cout << "IMU " << names[b] << ": Monte-Carlo trace / with the scale term " << sample / with
              << ", / without " << sample / without << "\n";
    EXPECT_NEAR(sample / with, 1.0, 0.10) << names[b];
    EXPECT_LT(without, 0.5 * sample) << names[b];
  }
}

// The covariance without a scale sigma, bit for bit as the build before the scale term gave it
// (hex floats printed from that build; the default flags, no -march=native).
TEST(ImuScaleFactor, ZeroSigmaLeavesTheCovarianceUnchanged) {
#ifdef __FMA__
  GTEST_SKIP() << "reference values are of the build without fused multiply-add";
#endif
  const auto samples = SimulateImu(Turning(), 0.0, 0.8, {});
  const Vector3d ba(0.05, -0.02, 0.1), bg(0.003, 0.01, -0.004);
  const Matrix15d P = ImuPreintegration::FromSamples(samples, ImuNoise{}, ba, bg).covariance();
  EXPECT_EQ(P(0, 0), 0x1.d2b49e7cdaaa8p-21);
  EXPECT_EQ(P(1, 4), 0x1.61a0e5d39471fp-26);
  EXPECT_EQ(P(3, 3), 0x1.8e4b286af42a4p-26);
  EXPECT_EQ(P(5, 7), 0x1.60bffa76dfd62p-26);
  EXPECT_EQ(P(8, 8), 0x1.3c35c0c5f4b19p-18);
  EXPECT_EQ(P(2, 13), 0x1.3da549b83e8e4p-39);
  EXPECT_EQ(P.sum(), 0x1.16c9af7a2b1f2p-15);
}

TEST(ImuScaleFactor, SigmasAreValidatedByName) {
  const auto field = [](double acc, double gyro) -> std::string {
    try {
      WithScale(acc, gyro).Validate();
    } catch (const ConfigError& e) {
      return e.field();
    }
    return "<no error>";
  };
  EXPECT_EQ(field(0.0, 0.1), "<no error>");
  EXPECT_EQ(field(-1e-3, 0.0), "imu.noise.acc_scale_sigma");
  EXPECT_EQ(field(0.0, 0.11), "imu.noise.gyro_scale_sigma");
  EXPECT_EQ(field(std::nan(""), 0.0), "imu.noise.acc_scale_sigma");
  OdometerNoise odo;
  odo.gyro_scale_sigma = std::numeric_limits<double>::infinity();
  EXPECT_THROW(odo.Validate(), ConfigError);
}

// ---- the wheel + gyro pre-integration ----------------------------------------------------

SE3 OffsetWheelFrame() {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3, Vector3d(0.2, -0.5, 1.0).normalized()));
  return SE3(q, Vector3d(0.4, -0.25, 0.6));
}

std::vector<OdometerSample> RescaledGyro(std::vector<OdometerSample> s, const Vector3d& bg,
                                         const Vector3d& sg) {
  for (OdometerSample& x : s) x.gyro -= sg.cwiseProduct(x.gyro - bg);
  return s;
}

TEST(OdometerScaleFactor, GyroScaleJacobianMatchesCentralDifferences) {
  const SE3 T_b_o = OffsetWheelFrame();
  const test::VehicleSim sim(test::FigureEightPath(30, 15, 2, 40), T_b_o);
  const auto samples = sim.Samples(2.0, 4.0, 100.0);
  const Vector3d bg(0.002, -0.001, 0.003);
  OdometerNoise noise;
  noise.gyro_scale_sigma = 1e-3;
  const auto pre = OdometerPreintegration::FromSamples(samples, noise, T_b_o, bg);
  const auto f = [&](const Eigen::VectorXd& d) {
    const auto p =
        OdometerPreintegration::FromSamples(RescaledGyro(samples, bg, d), noise, T_b_o, bg);
    Eigen::VectorXd out(6);
    out << p.alpha() - pre.alpha(), so3::LogQ(pre.delta_q().conjugate() * p.delta_q());
    return out;
  };
  const Eigen::MatrixXd numeric = NumericJacobian(f, 3, 1e-6);
  Eigen::MatrixXd analytic(6, 3);
  analytic << pre.d_alpha_d_gyro_scale(), pre.d_theta_d_gyro_scale();
  // The bias Jacobians' first-order E = I - [w]x dt: the same O(dt) tolerance as theirs
  // (odometer_preintegration_test.cpp).
  std::cout << "odometer gyro scale Jacobian: max relative error " << RelMaxError(analytic, numeric)
            << "\n";
  EXPECT_LT(RelMaxError(analytic, numeric), 5e-3) << "analytic\n"
                                                  << analytic << "\nnumeric\n"
                                                  << numeric;
}

// As for the IMU: without a scale sigma, the covariance of the build before the term, bit for bit.
TEST(OdometerScaleFactor, ZeroSigmaLeavesTheCovarianceUnchanged) {
#ifdef __FMA__
  GTEST_SKIP() << "reference values are of the build without fused multiply-add";
#endif
  const SE3 T_b_o = OffsetWheelFrame();
  const test::VehicleSim sim(test::FigureEightPath(30, 15, 2, 40), T_b_o);
  const Matrix9d P =
      OdometerPreintegration::FromSamples(sim.Samples(2.0, 4.0, 100.0), OdometerNoise{}, T_b_o,
                                          Vector3d(0.002, -0.001, 0.003))
          .covariance();
  EXPECT_EQ(P(0, 0), 0x1.94c00b27a188cp-11);
  EXPECT_EQ(P(1, 4), 0x1.fe97c0f785f6p-32);
  EXPECT_EQ(P(4, 4), 0x1.f9c02630d1ccp-25);
  EXPECT_EQ(P.sum(), 0x1.4d09dbe63d25ep-10);
}

// Drawn gyro scale errors alone (no other noise): the sample covariance of the deltas against
// the scale term, covariance(sigma) - covariance(0), traces within 10 % over 2000 runs.
TEST(OdometerScaleFactor, ScaleTermMatchesMonteCarloWithDrawnScaleErrors) {
  const SE3 T_b_o = OffsetWheelFrame();
  const test::VehicleSim sim(test::CirclePath(6.0, 3.0), T_b_o);
  const auto truth = sim.Samples(0.0, 2.0, 100.0);
  OdometerNoise noise;
  noise.gyro_scale_sigma = 5e-3;
  const auto nominal = OdometerPreintegration::FromSamples(truth, noise, T_b_o, Vector3d::Zero());
  OdometerNoise plain = noise;
  plain.gyro_scale_sigma = 0.0;
  const Matrix9d term =
      nominal.covariance() -
      OdometerPreintegration::FromSamples(truth, plain, T_b_o, Vector3d::Zero()).covariance();
  std::mt19937_64 rng(78);
  std::normal_distribution<double> n01;
  const int runs = 2000;
  Eigen::Matrix<double, 6, 6> S = Eigen::Matrix<double, 6, 6>::Zero();
  for (int r = 0; r < runs; ++r) {
    const Vector3d sg = noise.gyro_scale_sigma * Vector3d(n01(rng), n01(rng), n01(rng));
    std::vector<OdometerSample> meas = truth;
    for (OdometerSample& x : meas) x.gyro += sg.cwiseProduct(x.gyro);
    const auto est = OdometerPreintegration::FromSamples(meas, noise, T_b_o, Vector3d::Zero());
    Eigen::Matrix<double, 6, 1> e;
    e << est.alpha() - nominal.alpha(), so3::LogQ(nominal.delta_q().conjugate() * est.delta_q());
    S += e * e.transpose();
  }
  S /= runs;
  for (int b = 0; b < 2; ++b) {
    const double ratio =
        S.block<3, 3>(3 * b, 3 * b).trace() / term.block<3, 3>(3 * b, 3 * b).trace();
    std::cout << "odometer " << (b == 0 ? "alpha" : "theta") << ": Monte-Carlo trace / scale term "
              << ratio << "\n";
    EXPECT_NEAR(ratio, 1.0, 0.10) << (b == 0 ? "alpha" : "theta");
  }
}

}  // namespace
}  // namespace fusemap
