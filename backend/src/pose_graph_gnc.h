// Graduated non-convexity (GNC) with a truncated-least-squares (TLS) surrogate over a subset of
// a least-squares problem's residuals (the pose graph's loop edges), after Yang, Antonante,
// Tzoumas and Carlone, "Graduated Non-Convexity for Robust Spatial Perception" (2020).
//
// Each round solves the weighted problem, then sets every gated residual's weight in closed form
// from its chi^2 and the control parameter mu, and raises mu; at large mu the surrogate is the
// TLS cost, whose weights are 1 below the gate and 0 above it. The gate is a chi-square quantile
// times a noise scale; the scale may be re-estimated every round from the ungated residuals (the
// odometry chain), for problems whose stated noise cannot be trusted.
#pragma once

#include <ceres/loss_function.h>

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

namespace fusemap::gnc {

struct Options {
  double gate_chi2 = 16.81;  ///< chi-square quantile of the residual's dimension (6 dof, 99 %)
  /// The gate's units: the stated noise, the ungated residuals' noise, or the gated ones' own
  /// (their median; robust while fewer than half are outliers), re-estimated every round.
  enum class Scale { kStated, kUngated, kGated } scale = Scale::kGated;
  double mu_factor = 1.4;  ///< mu grows by this factor per round (the paper's value)
  int max_rounds = 100;
  /// A start whose median gated chi^2 is within this bound agrees with the gated residuals but
  /// for their outliers: TLS from the first round (mu = 1e6), without annealing, which at small
  /// mu gives the outliers nearly the weight of the drifted inliers. Otherwise the paper's convex
  /// start, mu0 = cbar2 / (2 max r2 - cbar2). 0: always the paper's.
  double trusted_start_median_chi2 = 60.0;
};

struct Result {
  int rounds = 0;
  int solver_iterations = 0;
  int rejected = 0;          ///< gated residuals with weight 0 at the end
  double noise_scale = 1.0;  ///< the last round's mean variance scale over the 6 components
  bool converged = false;    ///< weights binary and unchanged between two rounds
};

/// The TLS surrogate's weight of a residual with squared norm r2 (already divided by the noise
/// scale) for gate cbar2 and control parameter mu.
double TlsWeight(double r2, double cbar2, double mu);

using Residual = Eigen::Matrix<double, 6, 1>;

/// A fixed weight on a residual's chi^2 (GNC's weights); weight 0 drops the residual.
class WeightLoss final : public ceres::LossFunction {
 public:
  void Evaluate(double s, double rho[3]) const override {
    rho[0] = weight * s;
    rho[1] = weight;
    rho[2] = 0.0;
  }
  double weight = 1.0;
};

/// The variance of each component of whitened residuals `r` (those with `want` set), robustly:
/// the median of its squares over the chi-square median for 1 dof (0.4549); 1 when none.
Residual ComponentVariances(const std::vector<Residual>& r, const std::vector<char>& pick,
                            char want);

/// The problem GNC works on. `residuals` fills one whitened residual per block at the current
/// estimate;
/// `solve` minimizes the problem with `weights` (one per residual, ungated ones held at 1) and
/// returns its iterations; `final_round` asks for a solve to convergence.
struct Problem {
  std::vector<char> gated;
  std::function<void(std::vector<Residual>& r)> residuals;
  std::function<int(const std::vector<double>& weights, bool final_round)> solve;
};

/// Runs GNC-TLS from the current estimate; `weights` receives the final weights.
Result Run(const Problem& problem, const Options& options, std::vector<double>& weights);

}  // namespace fusemap::gnc
