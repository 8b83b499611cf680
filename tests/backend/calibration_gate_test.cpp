// The calibration's gate: Satterthwaite's effective dimension, and a gate that keeps the tail of
// a nearly one-dimensional residual in.
#include "fusemap/backend/calibration_gate.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace fusemap {
namespace {

// n residuals of dimension 3 whose components have standard deviations sigma.
std::vector<Eigen::VectorXd> Residuals(int n, const Eigen::Vector3d& sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> z;
  std::vector<Eigen::VectorXd> r(static_cast<size_t>(n), Eigen::VectorXd(3));
  for (Eigen::VectorXd& v : r) {
    for (int i = 0; i < 3; ++i) v[i] = sigma[i] * z(rng);
  }
  return r;
}

double ShareOutside(const std::vector<Eigen::VectorXd>& r) {
  const std::vector<char> in = calibration_gate::Within(r);
  int out = 0;
  for (const char c : in) out += c ? 0 : 1;
  return static_cast<double>(out) / static_cast<double>(r.size());
}

TEST(CalibrationGate, EffectiveDimensionOfIsotropicAndOneDimensionalResiduals) {
  std::vector<const Eigen::VectorXd*> p;
  const auto iso = Residuals(20000, {1.0, 1.0, 1.0}, 1);
  for (const auto& v : iso) p.push_back(&v);
  // tr(S)^2 / |S|_F^2 of a sample covariance of 20000: within 1 % of 3.
  EXPECT_NEAR(calibration_gate::EffectiveDimension(p), 3.0, 0.03);
  // Variances 1, 0.018, 0 (an encoder's forward, lateral and vertical parts): (1.018)^2 /
  // (1 + 0.018^2) = 1.036.
  p.clear();
  const auto flat = Residuals(20000, {1.0, std::sqrt(0.018), 0.0}, 2);
  for (const auto& v : flat) p.push_back(&v);
  EXPECT_NEAR(calibration_gate::EffectiveDimension(p), 1.036, 0.01);
}

TEST(CalibrationGate, KeepsTheTailOfANearlyOneDimensionalResidualIn) {
  // Gated at its 99.9 % point, a residual of the distribution the gate assumes leaves 0.1 %
  // outside. A gate drawn for chi^2(3) over chi^2(1)-like residuals left about 7.5 % outside;
  // with the effective dimension it leaves near 0.1 % (Wilson-Hilferty at m = 1 is 3 % off the
  // quantile, and the bulk below the median draws the shape towards the isotropic one: at most
  // 0.5 % is asserted).
  EXPECT_LT(ShareOutside(Residuals(20000, {1.0, std::sqrt(0.018), 0.0}, 3)), 0.005);
  EXPECT_LT(ShareOutside(Residuals(20000, {1.0, 1.0, 1.0}, 4)), 0.005);
}

TEST(CalibrationGate, OutliersStayOutAndFewFactorsKeepTheRowCount) {
  auto r = Residuals(2000, {1.0, std::sqrt(0.018), 0.0}, 5);
  for (int i = 0; i < 20; ++i) r[static_cast<size_t>(i)][0] = 10.0 + i;  // 1 %, 10 to 29 sigma
  const std::vector<char> in = calibration_gate::Within(r);
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(in[static_cast<size_t>(i)]) << i;
  // 29 factors of dimension 3 (fewer than 10 per row): the gate of chi^2(3), as without the
  // effective dimension: the same factors are in as with a gate computed by hand.
  const auto few = Residuals(29, {1.0, 0.1, 0.0}, 6);
  const std::vector<char> got = calibration_gate::Within(few);
  std::vector<double> ratios;
  const double med3 = calibration_gate::Chi2Quantile(3.0, 0.0);
  for (const auto& v : few) ratios.push_back(v.squaredNorm() / med3);
  std::nth_element(ratios.begin(), ratios.begin() + 14, ratios.end());
  const double gate = ratios[14] * calibration_gate::Chi2Quantile(3.0, 3.09);
  for (size_t i = 0; i < few.size(); ++i) EXPECT_EQ(got[i] != 0, few[i].squaredNorm() <= gate);
}

}  // namespace
}  // namespace fusemap
