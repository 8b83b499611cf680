// The GNSS noise split from fix residuals (gnss_noise_estimate.h): on residuals drawn with a known
// white + Gauss-Markov split, its gates, and on a key-frame graph whose configured split is
// wrong, where the estimate brings chi^2 / redundancy of the fixes and of the error state to 1.
#include "fusemap/backend/gnss_noise_estimate.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/conventions.h"

namespace fusemap {
namespace {

// Errors of n fixes dt apart: white variance w plus a Gauss-Markov process of variance c and
// correlation time tau, per axis.
std::vector<Eigen::Vector3d> DrawErrors(int n, double dt, double w, double c, double tau,
                                        unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  auto randn3 = [&] { return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)); };
  const double rho = std::exp(-dt / tau);
  Eigen::Vector3d b = std::sqrt(c) * randn3();
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < n; ++k) {
    if (k > 0) b = rho * b + std::sqrt(c * (1.0 - rho * rho)) * randn3();
    out.push_back(b + std::sqrt(w) * randn3());
  }
  return out;
}

std::vector<GnssResidualSample> Samples(const std::vector<Eigen::Vector3d>& z, double dt) {
  std::vector<GnssResidualSample> s;
  for (size_t k = 0; k < z.size(); ++k) s.push_back({dt * static_cast<double>(k), z[k]});
  return s;
}

// One hour of 1 Hz fixes, a quarter of their variance white, the rest correlated over 20 s: 180
// correlation times on three axes put the sampling error of the variances near 6 %, of tau
// near 10 %; tolerances 0.08 on the fraction, 12 % on the total, 30 % on tau.
TEST(GnssNoiseEstimate, RecoversAKnownSplit) {
  const std::vector<GnssResidualSample> s =
      Samples(DrawErrors(3600, 1.0, 0.25, 0.75, 20.0, 3), 1.0);
  const GnssNoiseEstimate e = EstimateGnssNoise(s);
  std::printf("total %.3f, white %.3f, correlated %.3f (fraction %.3f), tau %.1f s\n",
              e.total_scale, e.white_scale, e.correlated_scale, e.fraction(), e.tau_s);
  ASSERT_TRUE(e.valid) << e.reason;
  EXPECT_EQ(e.fixes, 3600);
  EXPECT_NEAR(e.total_scale, 1.0, 0.12);
  EXPECT_NEAR(e.fraction(), 0.75, 0.08);
  EXPECT_NEAR(e.tau_s / 20.0, 1.0, 0.3);
}

TEST(GnssNoiseEstimate, WhiteFixesGiveTheSmallestFraction) {
  const GnssNoiseEstimate e =
      EstimateGnssNoise(Samples(DrawErrors(600, 1.0, 4.0, 0.0, 1.0, 5), 1.0));
  ASSERT_TRUE(e.valid) << e.reason;
  EXPECT_NEAR(e.total_scale, 4.0, 0.4);
  EXPECT_LE(e.fraction(), 0.05);
}

TEST(GnssNoiseEstimate, GatesKeepFewOrShortRuns) {
  const std::vector<Eigen::Vector3d> z = DrawErrors(300, 1.0, 0.25, 0.75, 20.0, 7);
  GnssNoiseEstimateOptions few;
  few.min_fixes = 400;
  EXPECT_FALSE(EstimateGnssNoise(Samples(z, 1.0), few).valid);
  GnssNoiseEstimateOptions longer;
  longer.min_span_s = 400.0;  // the 300 fixes span 299 s
  const GnssNoiseEstimate e = EstimateGnssNoise(Samples(z, 1.0), longer);
  EXPECT_FALSE(e.valid);
  EXPECT_NE(e.reason.find("span"), std::string::npos) << e.reason;
  EXPECT_FALSE(EstimateGnssNoise({}).valid);
  // A gross error is left out, not taken for white noise.
  std::vector<GnssResidualSample> s = Samples(DrawErrors(600, 1.0, 0.25, 0.75, 20.0, 9), 1.0);
  const GnssNoiseEstimate clean = EstimateGnssNoise(s);
  s[100].z += Eigen::Vector3d(40.0, 0.0, 0.0);
  const GnssNoiseEstimate with_gross = EstimateGnssNoise(s);
  EXPECT_EQ(with_gross.outliers, clean.outliers + 1);
  EXPECT_NEAR(with_gross.total_scale / clean.total_scale, 1.0, 0.02);
}

// The demo's residuals, without the lidar's elevation error: white 0.2 and correlated 0.65 of the
// stated variance over 20 s (its estimate then: 0.19, 0.66, 20.3 s). With it the first solve's
// key frames sat about 2.6 m above the truth for most of the drive, about 1.25 of the stated
// vertical sigma: a constant in the up residuals. The fit has no constant term, so that offset
// reads as a slow GNSS error at the longest lag it resolves (a quarter of the run), and its
// square (a third of it per axis) joins the total. 12 min of 1 Hz fixes (36 correlation times;
// tau's sampling error near 20 %, this draw gives 13.8 s): tau within 35 % of 20 s without the
// offset and above twice that with it; the total's rise within 25 % of 1.25^2 / 3.
TEST(GnssNoiseEstimate, APathOffsetReadsAsASlowErrorAtTheLongestLag) {
  std::vector<GnssResidualSample> s = Samples(DrawErrors(720, 1.0, 0.2, 0.65, 20.0, 17), 1.0);
  const GnssNoiseEstimate clean = EstimateGnssNoise(s);
  for (GnssResidualSample& x : s) x.z.z() += 1.25;
  const GnssNoiseEstimate offset = EstimateGnssNoise(s);
  std::printf(
      "tau %.1f s -> %.1f s (longest lag %.0f s), total %.3f -> %.3f, fraction %.3f -> %.3f\n",
      clean.tau_s, offset.tau_s, 0.25 * offset.span_s, clean.total_scale, offset.total_scale,
      clean.fraction(), offset.fraction());
  ASSERT_TRUE(clean.valid && offset.valid);
  EXPECT_NEAR(clean.tau_s / 20.0, 1.0, 0.35);
  EXPECT_GT(offset.tau_s, 2.0 * 20.0);
  EXPECT_NEAR((offset.total_scale - clean.total_scale) / (1.25 * 1.25 / 3.0), 1.0, 0.25);
}

// A vehicle driving straight for 25 min with near-exact odometry, fixes at 1 Hz whose errors are
// 0.5 m white plus 1 m Gauss-Markov over 25 s, stated as their total (1.25 m^2 per axis). The
// graph starts with the configured split (99 % slow, tau 14.4 s): the fixes' white part is then
// understated 20-fold. Estimated from the residuals and applied (as fusemap's session does), the
// split comes within 0.1 of the true fraction (0.8) and 35 % of tau (60 correlation times: about
// 10 % sampling error), and chi^2 / redundancy of the fixes and of the error state comes within
// [0.7, 1.4], where the configured split gives more than 3 for the fixes (without a robust loss;
// the graph here has none).
TEST(GnssNoiseEstimate, CalibratedGraphIsConsistent) {
  const int n = 1500;
  const double dt = 1.0, speed = 10.0, f_conf = 0.99, tau_conf = 14.4;
  const Eigen::Matrix3d stated = 1.25 * Eigen::Matrix3d::Identity();
  const std::vector<Eigen::Vector3d> err = DrawErrors(n, dt, 0.25, 1.0, 25.0, 13);
  KeyFrameGraphConfig gc;
  gc.use.lidar = gc.use.imu = gc.use.loop = gc.use.wheel = false;
  gc.use.prior = gc.use.gnss = gc.use.odometry = true;
  KeyFrameGraph g(gc);
  RelativePoseMeasurement step;
  step.T_i_j = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(speed * dt, 0.0, 0.0));
  step.covariance = 1e-8 * Matrix6d::Identity();
  std::vector<Eigen::Vector3d> p_n;
  for (int k = 0; k < n; ++k) {
    NavState s;
    s.t_ns = SecToNs(dt * k);
    s.p = Eigen::Vector3d(speed * dt * k, 0.0, 0.0);
    g.AddKeyFrame(s);
    if (k > 0) {
      g.AddOdometry(k - 1, k, step);
      g.AddGnssErrorLink(k - 1, k, dt, tau_conf, f_conf * stated);
    } else {
      Matrix6d prior_cov = Matrix6d::Identity() * 1e-8;
      prior_cov.topLeftCorner<3, 3>() *= 1e14;
      g.AddPrior(0, s, prior_cov, Matrix9d::Identity());
      g.AddGnssErrorPrior(0, f_conf * stated);
    }
    p_n.push_back(s.p + err[static_cast<size_t>(k)]);
    g.AddGnssWithError(k, p_n.back(), (1.0 - f_conf) * stated);
  }
  g.Optimize(SolveKind::kBatch);
  const double configured = g.Consistency().by_type.at("gnss").robust_chi2_per_redundancy();
  const Eigen::Matrix3d L = stated.llt().matrixL().solve(Eigen::Matrix3d::Identity());
  GnssNoiseEstimate e;
  for (int round = 0; round < 3; ++round) {
    std::vector<GnssResidualSample> s;
    for (int k = 0; k < n; ++k) {
      s.push_back({dt * k, L * (p_n[static_cast<size_t>(k)] - g.State(k).p)});
    }
    e = EstimateGnssNoise(s);
    ASSERT_TRUE(e.valid) << e.reason;
    g.SetCovarianceScale(FactorType::kGnss, e.white_scale / (1.0 - f_conf));
    g.SetCovarianceScale(FactorType::kGnssError, e.correlated_scale / f_conf);
    g.SetGnssCorrelationTime(e.tau_s);
    g.Optimize(SolveKind::kBatch);
  }
  const ConsistencyReport c = g.Consistency();
  const double fixes = c.by_type.at("gnss").robust_chi2_per_redundancy();
  const double error_state = c.by_type.at("gnss_error").robust_chi2_per_redundancy();
  std::printf(
      "fraction %.3f, tau %.1f s, total %.3f; chi2/redundancy fixes %.2f (configured "
      "%.2f), error state %.2f\n",
      e.fraction(), e.tau_s, e.total_scale, fixes, configured, error_state);
  EXPECT_NEAR(e.fraction(), 0.8, 0.1);
  EXPECT_NEAR(e.tau_s / 25.0, 1.0, 0.35);
  EXPECT_GT(configured, 3.0);
  EXPECT_GT(fixes, 0.7);
  EXPECT_LT(fixes, 1.4);
  EXPECT_GT(error_state, 0.7);
  EXPECT_LT(error_state, 1.4);
}

}  // namespace
}  // namespace fusemap
