#include "fusemap/backend/calibration_gate.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>

namespace fusemap::calibration_gate {

namespace {
constexpr double kZ999 = 3.09;  // standard normal quantile at 99.9 %
constexpr int kMinFactorsPerDimension = 10;

// The gate for chi^2 of m[i] degrees of freedom; *core: the factors at or below the type's
// median ratio (the bulk, with no outlier in it).
std::vector<char> Gate(const std::vector<double>& chi2, const std::vector<double>& m,
                       std::vector<char>* core = nullptr) {
  std::vector<double> ratios(chi2.size());
  for (size_t i = 0; i < chi2.size(); ++i) ratios[i] = chi2[i] / Chi2Quantile(m[i], 0.0);
  std::vector<char> in(chi2.size(), 1);
  if (core) core->assign(chi2.size(), 1);
  if (ratios.empty()) return in;
  std::vector<double> sorted = ratios;
  const auto mid = sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2);
  std::nth_element(sorted.begin(), mid, sorted.end());
  const double spread = *mid;
  if (!(spread > 0.0)) return in;
  for (size_t i = 0; i < chi2.size(); ++i) {
    in[i] = chi2[i] <= spread * Chi2Quantile(m[i], kZ999);
    if (core) (*core)[i] = ratios[i] <= spread;
  }
  return in;
}
}  // namespace

double Chi2Quantile(double m, double z) {
  const double a = 2.0 / (9.0 * m);
  return m * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

double EffectiveDimension(const std::vector<const Eigen::VectorXd*>& residuals) {
  if (residuals.empty()) return 0.0;
  const Eigen::Index d = residuals.front()->size();
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(d, d);
  for (const Eigen::VectorXd* r : residuals) S.noalias() += *r * r->transpose();
  const double f2 = S.squaredNorm();
  if (!(f2 > 0.0)) return static_cast<double>(d);
  const double tr = S.trace();
  return std::clamp(tr * tr / f2, 1.0, static_cast<double>(d));
}

std::vector<char> Within(const std::vector<Eigen::VectorXd>& residuals, bool effective) {
  const size_t n = residuals.size();
  std::vector<double> chi2(n), m(n);
  for (size_t i = 0; i < n; ++i) {
    chi2[i] = residuals[i].squaredNorm();
    m[i] = static_cast<double>(residuals[i].size());
  }
  std::vector<char> core;
  const std::vector<char> first = Gate(chi2, m, &core);
  if (!effective) return first;
  std::map<Eigen::Index, std::vector<const Eigen::VectorXd*>> by_dimension;
  for (size_t i = 0; i < n; ++i) {
    if (core[i]) by_dimension[residuals[i].size()].push_back(&residuals[i]);
  }
  std::map<Eigen::Index, double> m_eff;
  for (const auto& [d, rs] : by_dimension) {
    if (static_cast<Eigen::Index>(rs.size()) >= kMinFactorsPerDimension * d) {
      m_eff[d] = EffectiveDimension(rs);
    }
  }
  if (m_eff.empty()) return first;
  for (size_t i = 0; i < n; ++i) {
    const auto it = m_eff.find(residuals[i].size());
    if (it != m_eff.end()) m[i] = it->second;
  }
  return Gate(chi2, m);
}

}  // namespace fusemap::calibration_gate
