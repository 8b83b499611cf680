#include "fusemap/backend/solve_report.h"

#include <cstdio>
#include <nlohmann/json.hpp>

namespace fusemap {

std::string FormatReport(const SolveReport& r) {
  std::string edges;
  for (const auto& [type, n] : r.edges_by_type) {
    if (!edges.empty()) edges += ", ";
    edges += type + " " + std::to_string(n);
  }
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "optimization %d (%s): %d vertices, %d edges (%s), %d iterations, %.1f ms, cost "
                "%.6g -> %.6g, %s",
                r.index, r.kind.c_str(), r.vertices, r.edges, edges.c_str(), r.iterations,
                r.time_s * 1e3, r.cost_before, r.cost_after,
                r.converged ? "converged" : "not converged");
  std::string line = buf;
  for (const std::string& note : r.notes) line += "; " + note;
  return line;
}

nlohmann::json ToJson(const SolveReport& r) {
  return nlohmann::json{{"index", r.index},
                        {"kind", r.kind},
                        {"vertices", r.vertices},
                        {"edges", r.edges},
                        {"edges_by_type", r.edges_by_type},
                        {"iterations", r.iterations},
                        {"time_s", r.time_s},
                        {"linear_solver_time_s", r.linear_solver_time_s},
                        {"evaluation_time_s", r.evaluation_time_s},
                        {"linear_solver", r.linear_solver},
                        {"cost_before", r.cost_before},
                        {"cost_after", r.cost_after},
                        {"relinearized_imu_factors", r.relinearized_imu_factors},
                        {"relinearized_wheel_factors", r.relinearized_wheel_factors},
                        {"converged", r.converged},
                        {"termination", r.termination},
                        {"notes", r.notes}};
}

}  // namespace fusemap
