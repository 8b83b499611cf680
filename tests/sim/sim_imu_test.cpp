// The simulated IMU, GNSS and wheel speed: noise-free IMU pre-integrated between true states gives
// a zero residual; noise and bias statistics follow the configured densities; GNSS outages,
// outliers and accuracy are as configured; the wheel speed carries its scale error.
#include <gtest/gtest.h>

#include <cmath>

#include "fusemap/preintegration/imu_preintegration.h"
#include "fusemap/preintegration/imu_samples.h"
#include "fusemap/sim/simulate.h"
#include "sim_test_util.h"

namespace fusemap::sim {
namespace {

SimConfig NoiseFree() {
  SimConfig c = test::ShortDrive();
  c.lidar.enabled = false;
  c.imu.noise = {0.0, 0.0, 0.0, 0.0};
  c.imu.acc_bias_init = 0.0;
  c.imu.gyro_bias_init = 0.0;
  return c;
}

TEST(SimImu, NoiseFreeImuPreintegratesToTheTruth) {
  const SimResult r = SimulateDrive(NoiseFree());
  ASSERT_GT(r.truth.size(), 3000u);
  const ImuNoise noise;  // only for the covariance
  double max_p = 0, max_th = 0, max_v = 0;
  const size_t step = 100;  // 1 s intervals
  for (size_t i = 0; i + step < r.truth.size(); i += step) {
    const NavState& xi = r.truth[i];
    const NavState& xj = r.truth[i + step];
    const std::vector<ImuSample> s = SliceImu(r.imu, xi.t_ns, xj.t_ns);
    const ImuPreintegration pre = ImuPreintegration::FromSamples(s, noise, xi.ba, xi.bg);
    const Vector15d res = pre.Residual(xi, xj);
    max_p = std::max(max_p, res.segment<3>(0).norm());
    max_th = std::max(max_th, res.segment<3>(3).norm());
    max_v = std::max(max_v, res.segment<3>(6).norm());
  }
  EXPECT_LT(max_p, 2e-4);   // m over 1 s
  EXPECT_LT(max_th, 1e-5);  // rad
  EXPECT_LT(max_v, 5e-4);   // m/s
}

TEST(SimImu, ConstantBiasIsWhatThePreintegrationRemoves) {
  SimConfig c = NoiseFree();
  c.imu.acc_bias_init = 0.1;
  c.imu.gyro_bias_init = 0.01;
  const SimResult r = SimulateDrive(c);
  const NavState& xi = r.truth[500];
  const NavState& xj = r.truth[800];
  EXPECT_GT(xi.ba.norm(), 0.01);
  EXPECT_EQ(xi.ba, xj.ba);  // no random walk
  const std::vector<ImuSample> s = SliceImu(r.imu, xi.t_ns, xj.t_ns);
  const Vector15d at_truth =
      ImuPreintegration::FromSamples(s, ImuNoise{}, xi.ba, xi.bg).Residual(xi, xj);
  // The same samples, but states that claim zero bias: the bias shows in the residual.
  NavState yi = xi, yj = xj;
  yi.ba.setZero();
  yi.bg.setZero();
  yj.ba.setZero();
  yj.bg.setZero();
  const Vector15d at_zero = ImuPreintegration::FromSamples(s, ImuNoise{}, Eigen::Vector3d::Zero(),
                                                           Eigen::Vector3d::Zero())
                                .Residual(yi, yj);
  EXPECT_LT(at_truth.head<9>().norm(), 1e-3);
  EXPECT_GT(at_zero.head<9>().norm(), 0.05);
}

TEST(SimImu, RestReadsGravityUp) {
  const SimResult r = SimulateDrive(NoiseFree());
  const ImuSample& s = r.imu[10];  // standing still at t = 0.1 s
  const Eigen::Vector3d up_b = r.truth[10].q.conjugate() * Eigen::Vector3d::UnitZ();
  EXPECT_LT((s.acc - kGravity * up_b).norm(), 1e-4);
  EXPECT_LT(s.gyro.norm(), 1e-5);
}

TEST(SimImu, WhiteNoiseAndBiasWalkFollowTheDensities) {
  SimConfig c = test::ShortDrive();
  c.lidar.enabled = false;
  c.imu.acc_bias_init = 0.0;
  c.imu.gyro_bias_init = 0.0;
  c.imu.noise.acc_bias_rw = 0.0;
  c.imu.noise.gyro_bias_rw = 0.0;
  const SimResult noisy = SimulateDrive(c);
  c.imu.noise = {0.0, 0.0, 0.0, 0.0};
  const SimResult clean = SimulateDrive(c);
  double sa = 0, sg = 0;
  const size_t n = noisy.imu.size();
  for (size_t k = 0; k < n; ++k) {
    sa += (noisy.imu[k].acc - clean.imu[k].acc).squaredNorm();
    sg += (noisy.imu[k].gyro - clean.imu[k].gyro).squaredNorm();
  }
  const double dt = 0.01;
  const ImuNoise d;
  EXPECT_NEAR(std::sqrt(sa / (3.0 * n)), d.acc_white / std::sqrt(dt),
              0.05 * d.acc_white / std::sqrt(dt));
  EXPECT_NEAR(std::sqrt(sg / (3.0 * n)), d.gyro_white / std::sqrt(dt),
              0.05 * d.gyro_white / std::sqrt(dt));

  // Bias random walk: increments with variance sigma_b^2 dt.
  SimConfig w = test::ShortDrive();
  w.lidar.enabled = false;
  const SimResult walk = SimulateDrive(w);
  double s2 = 0;
  for (size_t k = 1; k < walk.truth.size(); ++k)
    s2 += (walk.truth[k].ba - walk.truth[k - 1].ba).squaredNorm();
  const double sigma_step = std::sqrt(s2 / (3.0 * (walk.truth.size() - 1)));
  EXPECT_NEAR(sigma_step, d.acc_bias_rw * std::sqrt(dt), 0.05 * d.acc_bias_rw * std::sqrt(dt));
}

TEST(SimGnss, RateOutagesOutliersAndHonestAccuracy) {
  SimConfig c = test::ShortDrive();
  c.lidar.enabled = false;
  c.gnss.rate_hz = 5.0;
  c.gnss.outages = {{10.0, 20.0}};
  const SimResult r = SimulateDrive(c);
  double se = 0, su = 0;
  for (const SimGnssFix& f : r.gnss) {
    const double t = r.TrajTime(f.fix.t_ns);
    EXPECT_FALSE(t >= 10.0 && t <= 20.0) << t;
    const Eigen::Vector3d e = f.p_w_a_measured - f.p_w_a_true;
    se += e.head<2>().squaredNorm();
    su += e.z() * e.z();
    EXPECT_DOUBLE_EQ(std::sqrt(f.fix.cov_enu(0, 0)), c.gnss.sigma_h_m);
  }
  const double n = static_cast<double>(r.gnss.size());
  EXPECT_NEAR(n, 5.0 * (r.TrajTime(r.truth.back().t_ns) - 10.0), 2.0);
  EXPECT_NEAR(std::sqrt(se / (2 * n)), c.gnss.sigma_h_m, 0.15 * c.gnss.sigma_h_m);
  EXPECT_NEAR(std::sqrt(su / n), c.gnss.sigma_v_m, 0.15 * c.gnss.sigma_v_m);

  c.gnss.outlier_prob = 1.0;
  c.gnss.outlier_m = 30.0;
  const SimResult o = SimulateDrive(c);
  for (const SimGnssFix& f : o.gnss) {
    EXPECT_TRUE(f.outlier);
    EXPECT_GT((f.p_w_a_measured - f.p_w_a_true).head<2>().norm(), 25.0);
  }
}

TEST(SimWheel, ScaleErrorAndNoise) {
  SimConfig c = test::ShortDrive();
  c.lidar.enabled = false;
  c.wheel.scale_error = 0.03;
  const SimResult r = SimulateDrive(c);
  double num = 0, den = 0;
  for (size_t k = 0; k < r.wheel.size(); ++k) {
    num += r.wheel[k].speed * r.speed_true[k];
    den += r.speed_true[k] * r.speed_true[k];
  }
  EXPECT_NEAR(num / den, 1.03, 0.002);
}

}  // namespace
}  // namespace fusemap::sim
