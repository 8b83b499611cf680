#include "fusemap/backend/wheel_noise_split.h"

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include "fusemap/core/error.h"

namespace fusemap {
namespace {

/// A density the split leaves out: positive (the noise is validated), its variance negligible.
constexpr double kOff = 1e-12;

Eigen::MatrixXd CovarianceWith(const OdometerPreintegration& pre, const OdometerNoise& noise,
                               int n) {
  const OdometerPreintegration p = OdometerPreintegration::FromSamples(
      pre.samples(), noise, pre.T_b_o(), pre.lin_bg(), pre.lin_scale());
  return p.covariance().topLeftCorner(n, n);
}

}  // namespace

std::map<std::string, WheelNoisePart> WheelNoiseSplit(const OdometerFactor& factor,
                                                      double const* const* parameters,
                                                      double scale) {
  if (!(scale > 0.0)) throw NumericError("wheel noise split: the scale must be > 0");
  const int n = factor.num_residuals();
  Eigen::VectorXd e(n);
  if (!factor.Evaluate(parameters, e.data(), nullptr) || !e.allFinite()) {
    throw NumericError("wheel noise split: the residual could not be evaluated");
  }
  // e = L r with L^T L = P^-1, so P^-1 r = L^T e.
  const Eigen::VectorXd w = factor.sqrt_information().transpose() * e;
  const OdometerPreintegration& pre = factor.preintegration();
  const Eigen::MatrixXd P = pre.covariance().topLeftCorner(n, n);
  const Eigen::LLT<Eigen::MatrixXd> llt(P);
  if (llt.info() != Eigen::Success) {
    throw NumericError("wheel noise split: the covariance is not positive definite");
  }
  const auto without = [&](double OdometerNoise::*density) {
    OdometerNoise noise = pre.noise();
    noise.*density = kOff;
    return Eigen::MatrixXd(P - CovarianceWith(pre, noise, n));
  };
  std::map<std::string, Eigen::MatrixXd> parts = {{"forward", without(&OdometerNoise::speed)},
                                                  {"lateral", without(&OdometerNoise::lateral)},
                                                  {"vertical", without(&OdometerNoise::vertical)}};
  parts["gyro"] = P - parts["forward"] - parts["lateral"] - parts["vertical"];
  std::map<std::string, WheelNoisePart> split;
  for (const auto& [name, Pk] : parts) {
    WheelNoisePart& s = split[name];
    s.chi2 = w.dot(Pk * w) / scale;
    s.share = llt.solve(Pk).trace();
    const Eigen::MatrixXd& L = factor.sqrt_information();
    s.whitened = L * Pk * L.transpose();
  }
  return split;
}

}  // namespace fusemap
