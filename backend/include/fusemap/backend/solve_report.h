// What one optimization of the key-frame graph did, as the slides log it: vertices, edges by type,
// iterations, time, cost before -> after. Text for the apps to print, JSON for files.
#pragma once

#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace fusemap {

struct SolveReport {
  int index = 0;                     ///< 1 for the first optimization of a graph, then 2, ...
  std::string kind = "incremental";  ///< "incremental" or "batch"
  int vertices = 0;                  ///< key frames in the problem
  int edges = 0;                     ///< residual blocks
  std::map<std::string, int> edges_by_type;
  int iterations = 0;
  double time_s = 0.0;  ///< wall time of the solve (relinearization and checks included)
  double linear_solver_time_s = 0.0;  ///< of which the linear solver (factorizations, solves)
  double evaluation_time_s = 0.0;     ///< of which residual and Jacobian evaluation
  /// The sparse factorization used ("eigen_simplicial", "cholmod_supernodal", ...; "ceres" when
  /// ceres::Solve chose it).
  std::string linear_solver;
  double cost_before = 0.0;  ///< 1/2 sum |r|^2 (robust loss applied) at the start
  double cost_after = 0.0;
  int relinearized_imu_factors = 0;  ///< IMU factors re-integrated before this solve
  int relinearized_wheel_factors = 0;
  bool converged = false;
  std::string termination;
  std::vector<std::string> notes;
};

/// One line per report, e.g. "optimization 3 (incremental): 120 vertices, 358 edges (gnss 120,
/// imu 119, lidar 119), 6 iterations, 11.2 ms, cost 1.23e+04 -> 5.67e+01, converged".
std::string FormatReport(const SolveReport& report);
nlohmann::json ToJson(const SolveReport& report);

}  // namespace fusemap
