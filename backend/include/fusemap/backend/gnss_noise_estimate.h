// The split of a run's GNSS fix errors into white noise and a first-order Gauss-Markov error,
// estimated from the fix residuals of a solve (docs/math.md, "The GNSS error state"):
//
//   z_k = L_k (p_n,k - p_k - R_k p_b_a),   L_k^T L_k = Sigma_k^-1 (the fix's stated covariance)
//
// For errors white_scale Sigma_k of white noise plus correlated_scale Sigma_k of a Gauss-Markov
// process with correlation time tau, the per-axis autocovariance of z is
//
//   C(0) = white_scale + correlated_scale,   C(dt) = correlated_scale exp(-dt / tau)  (dt > 0).
//
// C(0) is the mean of z^2; C(dt) is binned over all fix pairs up to max lag (bin width: the median
// gap between consecutive fixes) up to a quarter of the run and fitted by exp(-dt / tau) on a
// grid of tau up to that longest lag (a longer one is not resolved), the amplitude in
// closed form for each tau (least squares weighed by the pairs per bin). Fixes with gross errors
// (|z|^2 beyond chi^2(3)'s 99.9 % quantile, scaled by the median) are left out first.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace fusemap {

struct GnssResidualSample {
  double t_s = 0.0;
  Eigen::Vector3d z = Eigen::Vector3d::Zero();  ///< whitened by the stated fix covariance
};

struct GnssNoiseEstimateOptions {
  int min_fixes = 100;  ///< fewer: not estimated
  /// A run spanning less time is not estimated: it shows too few independent stretches of a slow
  /// error to size it (the session asks for five configured correlation times).
  double min_span_s = 0.0;
  double min_fraction = 0.01;  ///< correlated / total is clamped to [min, max]
  double max_fraction = 0.99;
};

struct GnssNoiseEstimate {
  bool valid = false;  ///< false: the gate failed (reason says why); the figures may be partial
  std::string reason;
  int fixes = 0;     ///< used: within the gross-error gate
  int outliers = 0;  ///< left out: |z|^2 beyond the gate (the median-scaled 99.9 % of chi^2(3))
  double span_s = 0.0;
  double total_scale = 0.0;       ///< C(0): measured / stated variance
  double white_scale = 0.0;       ///< of the stated covariance, after the clamp
  double correlated_scale = 0.0;  ///< of the stated covariance, after the clamp
  double tau_s = 0.0;
  double fraction() const {
    return total_scale > 0.0 ? correlated_scale / (white_scale + correlated_scale) : 0.0;
  }
};

/// `samples` in time order. Never throws on few or degenerate samples: returns valid = false.
GnssNoiseEstimate EstimateGnssNoise(const std::vector<GnssResidualSample>& samples,
                                    const GnssNoiseEstimateOptions& options = {});

nlohmann::json ToJson(const GnssNoiseEstimate& e);

}  // namespace fusemap
