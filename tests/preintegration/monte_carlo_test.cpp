// Monte-Carlo check of the propagated covariance: seeded noisy IMU runs (white noise of variance
// sigma^2 / dt per sample, bias random walk) against the noise-free pre-integration.
#include <gtest/gtest.h>

#include <cmath>

#include "fusemap/core/so3.h"
#include "fusemap/preintegration/imu_preintegration.h"
#include "fusemap/preintegration/imu_scenario.h"

namespace fusemap {
namespace {

using Eigen::Vector3d;

// Chi-square quantile (Wilson-Hilferty), accurate to well under 1% for k >= 100.
double ChiSquareQuantile(double k, double z) {
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z * std::sqrt(a), 3.0);
}

struct MonteCarloResult {
  Matrix15d sample_cov;
  Matrix15d propagated;
  double mean_nees;
  int runs;
};

MonteCarloResult RunMonteCarlo(const ImuScenario& sc, const ImuNoise& noise, int runs, double T) {
  ImuSimOptions clean;
  clean.rate_hz = 200.0;
  const auto truth_samples = SimulateImu(sc, 0.0, T, clean);
  const auto truth =
      ImuPreintegration::FromSamples(truth_samples, noise, Vector3d::Zero(), Vector3d::Zero());

  std::vector<Vector15d> errors;
  errors.reserve(runs);
  for (int r = 0; r < runs; ++r) {
    ImuSimOptions noisy = clean;
    noisy.add_noise = true;
    noisy.noise = noise;
    noisy.seed = 1000u + static_cast<uint32_t>(r);
    std::vector<Vector3d> ba, bg;
    const auto samples = SimulateImu(sc, 0.0, T, noisy, &ba, &bg);
    const auto pre =
        ImuPreintegration::FromSamples(samples, noise, Vector3d::Zero(), Vector3d::Zero());
    Vector15d e;
    e.segment<3>(0) = pre.alpha() - truth.alpha();
    e.segment<3>(3) = so3::LogQ(truth.delta_q().conjugate() * pre.delta_q());
    e.segment<3>(6) = pre.beta() - truth.beta();
    // The error state of a bias is (linearisation bias - true bias), see docs/math.md.
    e.segment<3>(9) = -ba.back();
    e.segment<3>(12) = -bg.back();
    errors.push_back(e);
  }
  MonteCarloResult out;
  out.runs = runs;
  out.propagated = truth.covariance();
  out.sample_cov.setZero();
  for (const auto& e : errors) out.sample_cov += e * e.transpose();
  out.sample_cov /= runs;  // zero-mean errors: no mean is estimated
  const Eigen::LLT<Matrix15d> llt(out.propagated);
  double nees = 0.0;
  for (const auto& e : errors) nees += e.dot(llt.solve(e));
  out.mean_nees = nees / runs;
  return out;
}

void ExpectConsistent(const MonteCarloResult& mc, const char* name) {
  const char* blocks[] = {"alpha", "theta", "beta", "ba", "bg"};
  for (int b = 0; b < 5; ++b) {
    const Eigen::Matrix3d S = mc.sample_cov.block<3, 3>(3 * b, 3 * b);
    const Eigen::Matrix3d P = mc.propagated.block<3, 3>(3 * b, 3 * b);
    const double rel = (S - P).norm() / P.norm();
    EXPECT_LT(rel, 0.15) << name << " block " << blocks[b] << "\nsample\n"
                         << S << "\npropagated\n"
                         << P;
  }
  const double k = 15.0 * mc.runs;
  const double lo = ChiSquareQuantile(k, -2.5758) / mc.runs;
  const double hi = ChiSquareQuantile(k, 2.5758) / mc.runs;
  EXPECT_GT(mc.mean_nees, lo) << name;
  EXPECT_LT(mc.mean_nees, hi) << name;
}

ImuNoise MemsNoise() {
  ImuNoise n;
  n.acc_white = 0.02;
  n.gyro_white = 0.002;
  n.acc_bias_rw = 0.01;
  n.gyro_bias_rw = 0.0005;
  return n;
}

TEST(ImuMonteCarlo, CovarianceMatchesSampleCovarianceOnACircle) {
  ExpectConsistent(RunMonteCarlo(ImuScenario::Circle(10.0, 5.0), MemsNoise(), 2000, 1.0), "circle");
}

TEST(ImuMonteCarlo, CovarianceMatchesSampleCovarianceWhileRotatingAndAccelerating) {
  const ImuScenario sc = ImuScenario::ConstantRateAndAcceleration(
      so3::ExpQ(Vector3d(0.3, 0.0, 0.5)), Vector3d::Zero(), Vector3d(1, 2, 0),
      Vector3d(0.5, -0.8, 1.5), Vector3d(2.0, -1.0, 0.5));
  ExpectConsistent(RunMonteCarlo(sc, MemsNoise(), 2000, 1.0), "rotating");
}

// math.md's per-step noise Q = sigma^2 / dt would give half the continuous-time rotation variance:
// each raw sample enters two mid-point steps with weight 1/2. The propagated rotation variance
// at rest must be the continuous-time sigma_g^2 T (up to the two half-weighted end samples).
TEST(ImuMonteCarlo, RotationVarianceAtRestIsTheContinuousTimeOne) {
  ImuNoise n = MemsNoise();
  const double T = 1.0;
  const auto samples = SimulateImu(
      ImuScenario::AtRest(Eigen::Quaterniond::Identity(), Vector3d::Zero()), 0.0, T, {});
  const auto pre = ImuPreintegration::FromSamples(samples, n, Vector3d::Zero(), Vector3d::Zero());
  // Continuous time: white noise gives sigma_g^2 T, the gyro bias random walk sigma_bg^2 T^3 / 3.
  const double white = n.gyro_white * n.gyro_white * T;
  const double expected = white + n.gyro_bias_rw * n.gyro_bias_rw * T * T * T / 3.0;
  EXPECT_NEAR(pre.covariance()(3, 3) / expected, 1.0, 2e-3);
  // math.md's Q would have given about white / 2 + the random-walk part.
  const double math_md = 0.5 * white + (expected - white);
  EXPECT_GT(pre.covariance()(3, 3) / math_md, 1.9);
  // ...and the sample variance agrees with it, not with half of it.
  const MonteCarloResult mc = RunMonteCarlo(
      ImuScenario::AtRest(Eigen::Quaterniond::Identity(), Vector3d::Zero()), n, 2000, T);
  const double sample = mc.sample_cov.block<3, 3>(3, 3).trace() / 3.0;
  EXPECT_NEAR(sample / expected, 1.0, 0.15);
  EXPECT_GT(sample / math_md, 1.6);
}

}  // namespace
}  // namespace fusemap
