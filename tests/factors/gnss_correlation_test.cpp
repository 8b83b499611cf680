// GnssCorrelationScale: the covariance scale of fixes whose errors are a first-order
// Gauss-Markov process, checked by Monte Carlo against the spread of the weighted mean of such
// fixes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "fusemap/core/error.h"
#include "fusemap/factors/gnss_factor.h"

namespace fusemap {
namespace {

TEST(GnssCorrelationScale, WhiteAndFirstFixAreUnscaled) {
  EXPECT_DOUBLE_EQ(GnssCorrelationScale(0.0, 1.0), 1.0);
  EXPECT_DOUBLE_EQ(GnssCorrelationScale(20.0, 0.0), 1.0);
  // coth(dt / (2 tau)): about 2 tau / dt for dt << tau, 1 for dt >> tau.
  EXPECT_NEAR(GnssCorrelationScale(20.0, 1.0), 1.0 / std::tanh(1.0 / 40.0), 1e-9);
  EXPECT_NEAR(GnssCorrelationScale(20.0, 1e-3), 4e4, 1.0);
  EXPECT_NEAR(GnssCorrelationScale(1.0, 100.0), 1.0, 1e-12);
  EXPECT_THROW(GnssCorrelationScale(-1.0, 1.0), NumericError);
  EXPECT_THROW(GnssCorrelationScale(std::numeric_limits<double>::quiet_NaN(), 1.0), NumericError);
}

// N fixes 1 s apart of a constant position with Gauss-Markov errors (sigma 1, tau 20 s). The
// mean weighted by the scaled covariances claims the variance 1 / sum(1 / scale); over 2000 runs
// the measured variance matches it within 10 % (the sampling error of the variance is 3 %),
// while the white model's claim 1 / N is too small by a factor of about 2 tau / dt.
TEST(GnssCorrelationScale, MonteCarloVarianceOfTheMean) {
  const double sigma = 1.0, tau = 20.0, dt = 1.0;
  const int n = 2000, runs = 2000;
  const double rho = std::exp(-dt / tau);
  std::vector<double> w(n, 1.0 / GnssCorrelationScale(tau, dt));
  w[0] = 1.0 / GnssCorrelationScale(tau, 0.0);
  double w_sum = 0.0;
  for (double x : w) w_sum += x;
  const double claimed = sigma * sigma / w_sum;
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  double sq = 0.0;
  for (int r = 0; r < runs; ++r) {
    double e = sigma * normal(rng), m = 0.0;
    for (int k = 0; k < n; ++k) {
      if (k > 0) e = rho * e + sigma * std::sqrt(1.0 - rho * rho) * normal(rng);
      m += w[k] * e;
    }
    m /= w_sum;
    sq += m * m;
  }
  const double measured = sq / runs;
  std::printf("variance of the mean: measured / claimed %.3f, measured / white claim %.1f\n",
              measured / claimed, measured * n / (sigma * sigma));
  EXPECT_NEAR(measured / claimed, 1.0, 0.10);
  const double white_claim = sigma * sigma / n;
  EXPECT_GT(measured / white_claim, 20.0);
}

}  // namespace
}  // namespace fusemap
