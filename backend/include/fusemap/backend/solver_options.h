// The solver settings fusemap solves with, in one place, so the pose-graph solver, the key-frame
// graph and the benchmarks share them.
#pragma once

#include <ceres/solver.h>

#include <string>

#include "fusemap/backend/sparse_lm.h"

namespace fusemap {

struct SolverSettings {
  int max_iterations = 100;
  int num_threads = 2;
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  /// "fusemap": fusemap's own sparse Levenberg-Marquardt (SparseLm, Ceres' trust-region rules);
  /// "ceres": ceres::Solve with sparse normal Cholesky.
  std::string solver = "fusemap";
  /// "suite_sparse" (CHOLMOD) or "eigen_sparse" for the sparse Cholesky factorization; "auto":
  /// fusemap's solver picks by the fill of the factor (SparseFactorization::kByFill), Ceres
  /// takes SuiteSparse.
  std::string sparse_library = "suite_sparse";
  /// Throws ConfigError naming the field when a value is out of range.
  void Validate(const char* prefix) const;
};

/// Levenberg-Marquardt with sparse normal Cholesky (SuiteSparse), silent.
ceres::Solver::Options MakeSolverOptions(const SolverSettings& settings);
/// The same settings for SparseLm, which then starts with Gauss-Newton steps (gauss_newton_first).
SparseLmOptions MakeSparseLmOptions(const SolverSettings& settings);

}  // namespace fusemap
