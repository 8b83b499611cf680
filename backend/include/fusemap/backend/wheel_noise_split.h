// The encoder factor's chi^2 split by noise source. Its covariance is linear in the variances of
// the densities it is pre-integrated with, P = P_forward + P_lateral + P_vertical + P_gyro (each
// the pre-integration's covariance of that density alone; "gyro" holds the gyro white noise, its
// bias walk and its scale-factor term), so with Sigma = scale P and the raw residual r,
//   chi^2 = sum_k r^T Sigma^-1 (scale P_k) Sigma^-1 r,
// and each part's expected value for a right model is at most its share of the dimension,
// tr(P^-1 P_k) (the shares add up to the residual dimension; the redundancy takes its part of
// each). A part far above its share is the density that is stated too small.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>

#include "fusemap/factors/odometer_factor.h"

namespace fusemap {

struct WheelNoisePart {
  double chi2 = 0.0;   ///< the part's share of the factor's chi^2 (no robust loss)
  double share = 0.0;  ///< its share of the residual dimension, tr(P^-1 P_k)
  /// L P_k L^T (L^T L = P^-1): the part in the whitened residual's coordinates (the parts add
  /// up to the identity; share is its trace).
  Eigen::MatrixXd whitened;
};

/// The split of one factor at `parameters` (its blocks), whitened by `scale` times its
/// pre-integrated covariance: "forward", "lateral", "vertical", "gyro". Throws NumericError when
/// the residual cannot be evaluated or a covariance is not positive definite.
std::map<std::string, WheelNoisePart> WheelNoiseSplit(const OdometerFactor& factor,
                                                      double const* const* parameters,
                                                      double scale);

}  // namespace fusemap
