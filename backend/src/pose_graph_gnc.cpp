#include "pose_graph_gnc.h"

#include <algorithm>
#include <cmath>

namespace fusemap::gnc {

double TlsWeight(double r2, double cbar2, double mu) {
  if (r2 <= cbar2 * mu / (mu + 1.0)) return 1.0;
  if (r2 >= cbar2 * (mu + 1.0) / mu) return 0.0;
  return std::clamp(std::sqrt(cbar2 * mu * (mu + 1.0) / r2) - mu, 0.0, 1.0);
}

Residual ComponentVariances(const std::vector<Residual>& r, const std::vector<char>& pick,
                            char want) {
  constexpr double kMedianChi2Dof1 = 0.4549;
  Residual var = Residual::Ones();
  std::vector<double> sq;
  for (int i = 0; i < 6; ++i) {
    sq.clear();
    for (size_t k = 0; k < r.size(); ++k) {
      if (pick[k] == want) sq.push_back(r[k][i] * r[k][i]);
    }
    if (sq.empty()) return Residual::Ones();
    const auto mid = sq.begin() + static_cast<std::ptrdiff_t>(sq.size() / 2);
    std::nth_element(sq.begin(), mid, sq.end());
    var[i] = std::max(*mid / kMedianChi2Dof1, 1e-300);
  }
  return var;
}

namespace {

/// Each gated residual's chi^2 in this round's units; `scale` receives their mean variance.
void Chi2(const Problem& p, const Options& o, const std::vector<Residual>& r,
          std::vector<double>& chi2, double* scale) {
  Residual var = Residual::Ones();
  if (o.scale != Options::Scale::kStated) {
    var = ComponentVariances(r, p.gated, o.scale == Options::Scale::kGated ? 1 : 0);
  }
  *scale = var.mean();
  chi2.assign(r.size(), 0.0);
  for (size_t k = 0; k < r.size(); ++k) chi2[k] = r[k].cwiseAbs2().cwiseQuotient(var).sum();
}

}  // namespace

Result Run(const Problem& p, const Options& o, std::vector<double>& weights) {
  Result result;
  const size_t n = p.gated.size();
  const double cbar2 = o.gate_chi2;
  weights.assign(n, 1.0);
  std::vector<Residual> r(n);
  std::vector<double> chi2;
  // Weights from the residuals at the start (the graph's own poses: a least-squares round first
  // would let the outliers pull the estimate before any weight is set).
  p.residuals(r);
  Chi2(p, o, r, chi2, &result.noise_scale);
  double max_r2 = 0.0;
  for (size_t k = 0; k < n; ++k) {
    if (p.gated[k]) max_r2 = std::max(max_r2, chi2[k]);
  }
  if (max_r2 <= cbar2) {  // every gated residual within the gate: least squares is the answer
    result.solver_iterations += p.solve(weights, true);
    result.converged = true;
    return result;
  }
  double mu = cbar2 / (2.0 * max_r2 - cbar2);
  std::vector<double> gated_chi2;
  for (size_t k = 0; k < n; ++k) {
    if (p.gated[k]) gated_chi2.push_back(r[k].squaredNorm());
  }
  const auto mid = gated_chi2.begin() + static_cast<std::ptrdiff_t>(gated_chi2.size() / 2);
  std::nth_element(gated_chi2.begin(), mid, gated_chi2.end());
  constexpr double kTlsMu = 1e6;
  if (*mid <= o.trusted_start_median_chi2) mu = kTlsMu;
  std::vector<double> previous;
  for (result.rounds = 1; result.rounds <= o.max_rounds; ++result.rounds) {
    bool binary = true;
    for (size_t k = 0; k < n; ++k) {
      if (!p.gated[k]) continue;
      weights[k] = TlsWeight(chi2[k], cbar2, mu);
      binary = binary && (weights[k] == 0.0 || weights[k] == 1.0);
    }
    const bool done = binary && weights == previous;
    result.solver_iterations += p.solve(weights, done);
    p.residuals(r);
    if (done) {
      result.converged = true;
      break;
    }
    previous = weights;
    Chi2(p, o, r, chi2, &result.noise_scale);
    mu *= o.mu_factor;
  }
  if (!result.converged) {  // out of rounds: the weights rounded, solved to convergence
    result.rounds = o.max_rounds;
    for (size_t k = 0; k < n; ++k) {
      if (p.gated[k]) weights[k] = weights[k] >= 0.5 ? 1.0 : 0.0;
    }
    result.solver_iterations += p.solve(weights, true);
  }
  result.rejected = 0;
  for (size_t k = 0; k < n; ++k) result.rejected += p.gated[k] && weights[k] == 0.0;
  return result;
}

}  // namespace fusemap::gnc
