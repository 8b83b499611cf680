#include "fusemap/backend/consistency.h"

#include <cstdio>
#include <nlohmann/json.hpp>

namespace fusemap {

nlohmann::json ToJson(const FactorTypeConsistency& c) {
  nlohmann::json j = {{"factors", c.factors},
                      {"dof", c.dof},
                      {"chi2", c.chi2},
                      {"chi2_per_dof", c.chi2_per_dof()},
                      {"robust_chi2", c.robust_chi2},
                      {"robust_chi2_per_dof", c.robust_chi2_per_dof()},
                      {"covariance_scale", c.covariance_scale}};
  if (c.redundancy >= 0.0) {
    j["redundancy"] = c.redundancy;
    j["robust_chi2_per_redundancy"] = c.robust_chi2_per_redundancy();
  }
  if (c.gated_redundancy >= 0.0) {
    j["gated"] = {{"chi2", c.gated_chi2},
                  {"redundancy", c.gated_redundancy},
                  {"chi2_per_redundancy", c.gated_chi2_per_redundancy()},
                  {"outside_gate", c.outside_gate}};
  }
  for (const auto& [name, part] : c.noise_parts) {
    j["noise_parts"][name] = {{"chi2", part.first}, {"share", part.second}};
  }
  return j;
}

nlohmann::json ToJson(const ConsistencyReport& report) {
  nlohmann::json types = nlohmann::json::object();
  for (const auto& [name, c] : report.by_type) types[name] = ToJson(c);
  return {{"by_type", types},
          {"parameters", report.parameters},
          {"redundancy_computed", report.redundancy_computed},
          {"redundancy_probes", report.probes},
          {"redundancy_exact_rows", ConsistencyReport::kExactRows},
          {"dof_is", "residual dimension; redundancy = dof - tr(J_t H^-1 J_t^T)"}};
}

std::vector<std::string> FormatConsistency(const ConsistencyReport& report) {
  std::vector<std::string> lines;
  for (const auto& [name, c] : report.by_type) {
    char buf[320];
    int n =
        std::snprintf(buf, sizeof(buf),
                      "%-10s %5d factors, dof %6d, chi2/dof %.3g (robust %.3g), chi2/redundancy "
                      "%.3g",
                      name.c_str(), c.factors, c.dof, c.chi2_per_dof(), c.robust_chi2_per_dof(),
                      c.robust_chi2_per_redundancy());
    if (c.gated_redundancy > 0.0 && n > 0 && n < static_cast<int>(sizeof(buf))) {
      n += std::snprintf(buf + n, sizeof(buf) - static_cast<size_t>(n),
                         " (%.3g within the gate, %d outside)", c.gated_chi2_per_redundancy(),
                         c.outside_gate);
    }
    if (n > 0 && n < static_cast<int>(sizeof(buf))) {
      std::snprintf(buf + n, sizeof(buf) - static_cast<size_t>(n), ", covariance scale %.3g",
                    c.covariance_scale);
    }
    lines.emplace_back(buf);
  }
  return lines;
}

}  // namespace fusemap
